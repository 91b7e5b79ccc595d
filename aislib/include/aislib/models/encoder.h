#pragma once
// The encoder interface: masked input S0 -> hidden states h. An encoder never knows which head
// it feeds.

#include <torch/nn/module.h>

#include <string>

namespace aislib::models {

class Encoder : public torch::nn::Module {
 public:
  /// s0 [B, N, D+1] (zeros on padding), lengths [B] int64 (real frames of each sequence).
  /// Returns h [B, N, H], 0 on padding frames. Padding frames never influence real frames.
  virtual torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) = 0;
  /// H.
  virtual int64_t output_dim() const = 0;
  /// The registry name ("bilstm", "transformer").
  virtual std::string name() const = 0;
};

}  // namespace aislib::models

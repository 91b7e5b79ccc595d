#pragma once
// The paper's multi-layer bidirectional LSTM encoder: h = BiLSTM(S0), H = 2 * hidden.

#include <torch/arg.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/rnn.h>
#include <torch/nn/pimpl.h>

#include "aislib/models/encoder.h"

namespace aislib::models {

struct BiLstmEncoderOptions {
  explicit BiLstmEncoderOptions(int64_t input_dim) : input_dim_(input_dim) {}
  /// D + 1 (the pose and the mask bit of S0).
  TORCH_ARG(int64_t, input_dim);
  /// Hidden units per direction (paper: 256).
  TORCH_ARG(int64_t, hidden) = 256;
  /// Stacked LSTM layers (paper: 2).
  TORCH_ARG(int64_t, layers) = 2;
  /// Dropout between LSTM layers (torch semantics; ignored with one layer).
  TORCH_ARG(double, dropout) = 0.0;
  /// 0: S0 feeds the LSTM directly; otherwise a linear map D+1 -> input_projection first.
  TORCH_ARG(int64_t, input_projection) = 0;
};

/// Sequences are packed (pack_padded_sequence), so padded frames are never read by the LSTM in
/// either direction: the backward pass of each sequence starts at its own last real frame.
class BiLstmEncoderImpl : public Encoder {
 public:
  explicit BiLstmEncoderImpl(const BiLstmEncoderOptions& options);
  torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) override;
  int64_t output_dim() const override { return 2 * options.hidden(); }
  std::string name() const override { return "bilstm"; }
  void pretty_print(std::ostream& stream) const override;

  BiLstmEncoderOptions options;

 private:
  torch::nn::Linear projection_{nullptr};
  torch::nn::LSTM lstm_{nullptr};
};
TORCH_MODULE(BiLstmEncoder);

}  // namespace aislib::models

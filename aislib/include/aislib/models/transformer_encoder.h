#pragma once
// A Transformer encoder with the same interface as the Bi-LSTM (the paper's future work for long
// gaps): S0 -> linear -> + positions -> post-norm self-attention layers with a key-padding mask.

#include <torch/arg.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/embedding.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "aislib/models/encoder.h"

namespace aislib::models {

enum class PositionEncoding { kSinusoidal, kLearned };

struct TransformerEncoderOptions {
  explicit TransformerEncoderOptions(int64_t input_dim) : input_dim_(input_dim) {}
  /// D + 1.
  TORCH_ARG(int64_t, input_dim);
  /// Model width H (divisible by heads; even for sinusoidal positions).
  TORCH_ARG(int64_t, width) = 256;
  TORCH_ARG(int64_t, layers) = 4;
  /// Attention heads.
  TORCH_ARG(int64_t, heads) = 8;
  /// Hidden width of each layer's feed-forward block.
  TORCH_ARG(int64_t, feedforward) = 1024;
  TORCH_ARG(double, dropout) = 0.1;
  /// Absolute frame positions: fixed sinusoids (any length) or a learned table (max_length).
  TORCH_ARG(PositionEncoding, positions) = PositionEncoding::kSinusoidal;
  /// Learned positions only: longest sequence accepted.
  TORCH_ARG(int64_t, max_length) = 1024;
  /// Feed-forward activation: false = ReLU, true = GELU.
  TORCH_ARG(bool, gelu) = false;
};

/// Padded frames are masked as keys, so no real frame attends to them; every other operation is
/// per frame. Outputs on padded frames are set to 0.
class TransformerEncoderImpl : public Encoder {
 public:
  explicit TransformerEncoderImpl(const TransformerEncoderOptions& options);
  torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) override;
  int64_t output_dim() const override { return options.width(); }
  std::string name() const override { return "transformer"; }
  void pretty_print(std::ostream& stream) const override;

  TransformerEncoderOptions options;

 private:
  torch::nn::Linear input_{nullptr};
  torch::nn::Embedding position_table_{nullptr};
  torch::nn::ModuleList layers_{nullptr};
};
TORCH_MODULE(TransformerEncoder);

/// The sinusoidal table [n, width]: pe[t, 2i] = sin(t / 10000^(2i/width)), pe[t, 2i+1] = cos(.).
torch::Tensor sinusoidal_positions(int64_t n, int64_t width, torch::TensorOptions options = {});

}  // namespace aislib::models

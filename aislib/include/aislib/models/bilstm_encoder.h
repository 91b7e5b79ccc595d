#pragma once
// The paper's multi-layer bidirectional LSTM encoder: h = BiLSTM(S0), H = 2 * hidden.

#include <torch/arg.h>
#include <torch/nn/modules/container/modulelist.h>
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

/// Each layer runs one unidirectional LSTM per direction. The forward LSTM reads frames
/// 0, 1, ...; the backward LSTM reads each sequence reversed within its own length
/// (len-1, ..., 0, then the padding). Both are causal, so every real frame's state depends on real
/// frames only: padding never influences real frames in either direction, exactly as with
/// pack_padded_sequence (checked against torch's packed bidirectional LSTM in the tests), but
/// without the packed path, whose CPU backward pass is an order of magnitude slower.
class BiLstmEncoderImpl : public Encoder {
 public:
  explicit BiLstmEncoderImpl(const BiLstmEncoderOptions& options);
  torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) override;
  int64_t output_dim() const override { return 2 * options.hidden(); }
  std::string name() const override { return "bilstm"; }
  void pretty_print(std::ostream& stream) const override;

  BiLstmEncoderOptions options;
  /// Layer l's LSTMs, one direction each (1 layer, unidirectional, batch-first).
  torch::nn::ModuleList forward_lstm{nullptr};
  torch::nn::ModuleList backward_lstm{nullptr};

 private:
  torch::nn::Linear projection_{nullptr};
};
TORCH_MODULE(BiLstmEncoder);

/// Reverses every sequence of x [B, N, F] within its length (frame t < len goes to len-1-t);
/// padding frames stay in place. Its own inverse.
torch::Tensor reverse_within_lengths(const torch::Tensor& x, const torch::Tensor& lengths);

}  // namespace aislib::models

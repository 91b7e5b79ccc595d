#pragma once
// CITL (Mo et al. 2023) as an encoder: three Transformers with RMSNorm and learned relative
// position biases.
//   1. The keyframe encoder: self-attention among the keyframe tokens (keyposes -> width).
//   2. The intermediate-token generator: one query per frame, built from its time index
//      (sinusoids -> linear), self-attending among the queries and cross-attending to the
//      encoded keyframe tokens.
//   3. The decoder: the keyframe tokens at key frames and the generated tokens elsewhere,
//      self-attending over the whole sequence.
// Paired with the `direct` head and enforce_keyposes (the keyframes are written back as hard
// constraints).

#include <torch/arg.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "aislib/models/attention.h"
#include "aislib/models/encoder.h"

namespace aislib::models {

struct CitlOptions {
  explicit CitlOptions(int64_t input_dim) : input_dim_(input_dim) {}
  /// D + 1.
  TORCH_ARG(int64_t, input_dim);
  /// Token width H (original: 512).
  TORCH_ARG(int64_t, width) = 512;
  /// Attention heads (original: 8); divide width.
  TORCH_ARG(int64_t, heads) = 8;
  /// Layers of the keyframe encoder, the generator and the decoder (original: 8 each).
  TORCH_ARG(int64_t, encoder_layers) = 8;
  TORCH_ARG(int64_t, generator_layers) = 8;
  TORCH_ARG(int64_t, decoder_layers) = 8;
  /// Hidden width of every feed-forward block.
  TORCH_ARG(int64_t, feedforward) = 2048;
  TORCH_ARG(double, dropout) = 0.1;
  /// Relative frame offsets are clipped to [-max_distance, max_distance]; one learned bias per
  /// head and offset, per Transformer.
  TORCH_ARG(int64_t, max_distance) = 128;
  /// Kernel of the temporal convolutions before and after the decoder's self-attention layers, in
  /// the released code (MiniEval/citl; k = 3), each residual: x + conv(x). 0: none, as the paper
  /// describes. They smooth the decoded tokens along time.
  TORCH_ARG(int64_t, decoder_conv) = 0;
};

/// One pre-norm layer: RMSNorm -> self-attention (+ RMSNorm -> cross-attention) -> RMSNorm ->
/// feed-forward (GELU), each residual.
class CitlLayerImpl : public torch::nn::Module {
 public:
  CitlLayerImpl(const CitlOptions& options, bool cross_attention);
  /// x [B, N, W]; self_mask [B, N] the tokens x may attend to; memory/memory_mask the keyframe
  /// tokens (cross-attention layers only); bias [heads, N, N] relative positions.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& self_mask,
                        const torch::Tensor& bias, const torch::Tensor& memory = {},
                        const torch::Tensor& memory_mask = {});

 private:
  double dropout_;
  RmsNorm norm_self{nullptr}, norm_cross{nullptr}, norm_ff{nullptr};
  Attention self_attention{nullptr}, cross_attention{nullptr};
  torch::nn::Linear ff1{nullptr}, ff2{nullptr};
};
TORCH_MODULE(CitlLayer);

class CitlImpl : public Encoder {
 public:
  explicit CitlImpl(const CitlOptions& options);
  torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) override;
  int64_t output_dim() const override { return options.width(); }
  std::string name() const override { return "citl"; }
  void pretty_print(std::ostream& stream) const override;

  CitlOptions options;

 private:
  torch::Tensor relative_bias(const torch::Tensor& table, int64_t n) const;
  torch::nn::Linear keyframe_input_{nullptr}, query_input_{nullptr};
  torch::Tensor encoder_bias_, generator_bias_, decoder_bias_;  // [heads, 2 max_distance + 1]
  torch::nn::ModuleList encoder_{nullptr}, generator_{nullptr}, decoder_{nullptr};
  RmsNorm final_norm_{nullptr};
  torch::nn::Conv1d decoder_conv_in_{nullptr}, decoder_conv_out_{nullptr};  // decoder_conv > 0
};
TORCH_MODULE(Citl);

}  // namespace aislib::models

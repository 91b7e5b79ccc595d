#pragma once
// Δ-Interpolator (Oreshkin et al. 2022) as an encoder: a Transformer over context tokens (the
// keyposes, made relative to the sequence's last keypose) and target tokens (the missing frames:
// zero pose plus learned embeddings of the frame's index in its gap and of the gap's length).
// Residual blocks of multi-head attention and a residual MLP; every token (context and target)
// attends to the context tokens only, with the same weights. Paired with the `slerp_offset` head,
// the output is the original's delta added to a SLERP/linear interpolation of the keyposes.

#include <torch/arg.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/embedding.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "aislib/models/encoder.h"

namespace aislib::models {

struct DeltaInterpolatorOptions {
  explicit DeltaInterpolatorOptions(int64_t input_dim) : input_dim_(input_dim) {}
  /// D + 1.
  TORCH_ARG(int64_t, input_dim);
  /// Token width H (original: 1024).
  TORCH_ARG(int64_t, width) = 1024;
  /// Residual attention + MLP blocks (original: 6).
  TORCH_ARG(int64_t, blocks) = 6;
  /// Attention heads (original: 8); divide width.
  TORCH_ARG(int64_t, heads) = 8;
  /// Linear layers of each block's residual MLP (original: 3).
  TORCH_ARG(int64_t, mlp_layers) = 3;
  /// In the residual MLPs and on the attention weights (original: 0.2).
  TORCH_ARG(double, dropout) = 0.2;
  /// Width of the frame-index and gap-length embeddings and of the sinusoidal time features
  /// (original: 32); even.
  TORCH_ARG(int64_t, embedding_dim) = 32;
  /// Rows of each embedding table (original: 256); larger indices use the last row.
  TORCH_ARG(int64_t, table_size) = 256;
};

class DeltaInterpolatorImpl : public Encoder {
 public:
  explicit DeltaInterpolatorImpl(const DeltaInterpolatorOptions& options);
  torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) override;
  int64_t output_dim() const override { return options.width(); }
  std::string name() const override { return "delta_interpolator"; }
  void pretty_print(std::ostream& stream) const override;

  DeltaInterpolatorOptions options;

 private:
  torch::nn::Embedding frame_index_{nullptr}, gap_length_{nullptr};
  torch::nn::Linear input_{nullptr};
  torch::nn::ModuleList attention_{nullptr}, mlp_{nullptr}, norm1_{nullptr}, norm2_{nullptr};
};
TORCH_MODULE(DeltaInterpolator);

}  // namespace aislib::models

#pragma once
// Pieces shared by the Transformer baselines (Δ-Interpolator, CITL): the key frames and the
// surrounding keyposes read back from S0, multi-head attention with a key mask and an optional
// additive bias (relative positions), and RMSNorm.

#include <torch/arg.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

namespace aislib::models {

/// What an encoder can read from S0 [B, N, D+1] and the lengths [B].
struct FrameMasks {
  torch::Tensor valid;       ///< [B, N] bool: t < length
  torch::Tensor keymask;     ///< [B, N] bool: valid and not masked (S0's last channel is 0)
  torch::Tensor prev_index;  ///< [B, N] int64: l(t), the last key frame <= t
  torch::Tensor next_index;  ///< [B, N] int64: r(t), the first key frame >= t
};

/// Frame 0 and frame length-1 of every sequence are keyposes (rig::make_masked_batch), so l(t)
/// and r(t) always exist on real frames; on padding both are length-1.
FrameMasks frame_masks(const torch::Tensor& s0, const torch::Tensor& lengths);

struct AttentionOptions {
  AttentionOptions(int64_t width, int64_t heads) : width_(width), heads_(heads) {}
  TORCH_ARG(int64_t, width);
  /// Divides width.
  TORCH_ARG(int64_t, heads);
  /// On the attention weights.
  TORCH_ARG(double, dropout) = 0.0;
};

/// softmax(q k^T / sqrt(d) + bias, masked to the allowed keys) v, per head, then an output map.
class AttentionImpl : public torch::nn::Module {
 public:
  explicit AttentionImpl(const AttentionOptions& options);
  /// query [B, L, W], context [B, S, W], key_mask [B, S] bool (true = may be attended; every row
  /// needs one), bias undefined or broadcastable to [B, heads, L, S]. Returns [B, L, W].
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& context,
                        const torch::Tensor& key_mask, const torch::Tensor& bias = {});

  AttentionOptions options;
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, out{nullptr};
};
TORCH_MODULE(Attention);

/// x / sqrt(mean(x^2) + eps) * gain, over the last dimension (Zhang & Sennrich 2019).
class RmsNormImpl : public torch::nn::Module {
 public:
  explicit RmsNormImpl(int64_t width, double eps = 1e-6);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor gain;
  double eps;
};
TORCH_MODULE(RmsNorm);

}  // namespace aislib::models

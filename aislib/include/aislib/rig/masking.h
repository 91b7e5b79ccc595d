#pragma once
// The masked network input S0 and the surrounding keyposes p_prev / p_next (paper, "Data
// representation and notations"), for batched, padded, variable-length sequences.

#include <torch/types.h>

namespace aislib::rig {

/// Everything a model needs about one batch.
struct MaskedBatch {
  torch::Tensor s0;  ///< [B, N, D+1]: [p_t, 0] at keyposes, [0_D, 1] elsewhere, zeros on padding
  torch::Tensor keymask;     ///< [B, N] bool: true at input keyposes (never on padding)
  torch::Tensor valid;       ///< [B, N] bool: true on real frames, false on padding
  torch::Tensor lengths;     ///< [B] int64
  torch::Tensor prev_index;  ///< [B, N] int64: l(t) = max{k in I, k <= t}
  torch::Tensor next_index;  ///< [B, N] int64: r(t) = min{k in I, k >= t}
  torch::Tensor p_prev;      ///< [B, N, D] = p_{l(t)}
  torch::Tensor p_next;      ///< [B, N, D] = p_{r(t)}
  torch::Tensor w;           ///< [B, N]: (t - l(t)) / (r(t) - l(t)), 0 at keyposes and on padding
};

/// poses [B, N, D] (padding rows may hold anything), keymask [B, N] bool, lengths [B] int64.
/// Frames 0 and lengths[b]-1 are always treated as keyposes (the paper's k_0 = 0, k_{K-1} = N-1),
/// whatever keymask says. On padding frames (t >= lengths[b]) s0 is all zeros, keymask false,
/// l(t) = r(t) = lengths[b]-1, and w = 0. Throws std::invalid_argument on inconsistent shapes and
/// on poses that require grad (the batch is input data; it is built without autograd). float64
/// poses give float64 outputs; other dtypes are computed in float32 and cast back.
MaskedBatch make_masked_batch(const torch::Tensor& poses, const torch::Tensor& keymask,
                              const torch::Tensor& lengths);

/// Boolean mask [N] from sorted keypose indices.
torch::Tensor keymask_from_indices(const std::vector<int64_t>& keys, int64_t num_frames);

}  // namespace aislib::rig

#include "aislib/rig/masking.h"

#include "aislib/core/error.h"

#include <torch/torch.h>

#include <stdexcept>

namespace aislib::rig {

MaskedBatch make_masked_batch(const torch::Tensor& poses, const torch::Tensor& keymask,
                              const torch::Tensor& lengths) {
  if (poses.dim() != 3) throw std::invalid_argument("poses must be [B, N, D]");
  const int64_t B = poses.size(0), N = poses.size(1), D = poses.size(2);
  if (keymask.dim() != 2 || keymask.size(0) != B || keymask.size(1) != N) {
    throw std::invalid_argument("keymask must be [B, N] = [" + std::to_string(B) + ", " +
                                std::to_string(N) + "]");
  }
  if (lengths.dim() != 1 || lengths.size(0) != B)
    throw std::invalid_argument("lengths must be [B]");
  auto len = lengths.to(torch::kLong).to(poses.device());
  if (B > 0 && (len.min().item<int64_t>() < 1 || len.max().item<int64_t>() > N)) {
    throw std::invalid_argument("lengths must lie in [1, N]");
  }
  auto opts_long = torch::TensorOptions().dtype(torch::kLong).device(poses.device());
  auto t = torch::arange(N, opts_long).unsqueeze(0).expand({B, N});
  auto last = (len - 1).unsqueeze(1);  // [B, 1]
  auto valid = t < len.unsqueeze(1);
  // k_0 = 0 and k_{K-1} = N_b - 1 are always keyposes.
  auto key = (keymask.to(torch::kBool).to(poses.device()) | (t == 0) | (t == last)) & valid;

  auto prev = std::get<0>(torch::where(key, t, torch::full_like(t, -1)).cummax(1));
  auto next_candidates = torch::where(key, t, torch::full_like(t, N)).flip({1});
  auto next = std::get<0>(next_candidates.cummin(1)).flip({1});
  // Padding frames point at the sequence's last keypose.
  prev = torch::where(valid, prev, last.expand({B, N}));
  next = torch::where(valid, next, last.expand({B, N}));

  auto span = (next - prev).to(poses.scalar_type());
  auto w = torch::where(span > 0, (t - prev).to(poses.scalar_type()) / span.clamp_min(1),
                        torch::zeros_like(span));

  MaskedBatch out;
  out.keymask = key;
  out.valid = valid;
  out.lengths = len;
  out.prev_index = prev;
  out.next_index = next;
  out.p_prev = poses.gather(1, prev.unsqueeze(2).expand({B, N, D}));
  out.p_next = poses.gather(1, next.unsqueeze(2).expand({B, N, D}));
  out.w = w;
  // where(), not a product: padding rows may hold NaN and must not leak into S0.
  auto maskbit = (valid & ~key).unsqueeze(2).to(poses.scalar_type());
  out.s0 =
      torch::cat({torch::where(key.unsqueeze(2), poses, torch::zeros_like(poses)), maskbit}, 2);
  return out;
}

torch::Tensor keymask_from_indices(const std::vector<int64_t>& keys, int64_t num_frames) {
  auto mask = torch::zeros({num_frames}, torch::kBool);
  auto acc = mask.accessor<bool, 1>();
  for (int64_t k : keys) {
    if (k < 0 || k >= num_frames) {
      throw core::DataError("keypose " + std::to_string(k) + " is outside the clip (frames 0 to " +
                            std::to_string(num_frames - 1) + ")");
    }
    acc[k] = true;
  }
  return mask;
}

}  // namespace aislib::rig

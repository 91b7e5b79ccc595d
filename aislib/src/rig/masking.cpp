#include "aislib/rig/masking.h"

#include <torch/torch.h>

#include <stdexcept>

#include "aislib/core/error.h"

namespace aislib::rig {

namespace {

// One pass per sequence over raw memory. The trainer's data worker builds a batch per step and
// inference one per request: the 30 small torch ops this replaced (where, cummax, flip, gather,
// cat) took about 0.4 ms at batch 16 x 64 frames, 4 % of a quick-scale bf16 step.
template <typename T>
void fill_masked(const torch::Tensor& poses, const bool* keymask, const int64_t* len,
                 MaskedBatch& out) {
  const int64_t B = poses.size(0), N = poses.size(1), D = poses.size(2);
  const T* p = poses.data_ptr<T>();
  bool* key = out.keymask.data_ptr<bool>();
  bool* valid = out.valid.data_ptr<bool>();
  int64_t* prev = out.prev_index.data_ptr<int64_t>();
  int64_t* next = out.next_index.data_ptr<int64_t>();
  T* w = out.w.data_ptr<T>();
  T* p_prev = out.p_prev.data_ptr<T>();
  T* p_next = out.p_next.data_ptr<T>();
  T* s0 = out.s0.data_ptr<T>();
  for (int64_t b = 0; b < B; ++b) {
    const int64_t n = len[b], row = b * N;
    // k_0 = 0 and k_{K-1} = N_b - 1 are always keyposes.
    for (int64_t t = 0; t < N; ++t) {
      valid[row + t] = t < n;
      key[row + t] = t < n && (keymask[row + t] || t == 0 || t == n - 1);
    }
    int64_t last_key = 0;
    for (int64_t t = 0; t < N; ++t) {
      if (key[row + t]) last_key = t;
      prev[row + t] = t < n ? last_key : n - 1;  // padding frames point at the last keypose
    }
    int64_t next_key = n - 1;
    for (int64_t t = N - 1; t >= 0; --t) {
      if (t < n && key[row + t]) next_key = t;
      next[row + t] = t < n ? next_key : n - 1;
    }
    for (int64_t t = 0; t < N; ++t) {
      const int64_t a = prev[row + t], c = next[row + t];
      w[row + t] = c > a ? static_cast<T>(t - a) / static_cast<T>(c - a) : T(0);
      const T* pa = p + (row + a) * D;
      const T* pc = p + (row + c) * D;
      const T* pt = p + (row + t) * D;
      T* dst_prev = p_prev + (row + t) * D;
      T* dst_next = p_next + (row + t) * D;
      T* dst_s0 = s0 + (row + t) * (D + 1);
      const bool is_key = key[row + t];
      for (int64_t d = 0; d < D; ++d) {
        dst_prev[d] = pa[d];
        dst_next[d] = pc[d];
        // A copy, not a product: padding rows may hold NaN and must not leak into S0.
        dst_s0[d] = is_key ? pt[d] : T(0);
      }
      dst_s0[D] = valid[row + t] && !is_key ? T(1) : T(0);
    }
  }
}

}  // namespace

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
  if (poses.requires_grad()) {
    throw std::invalid_argument(
        "poses must not require grad: the masked batch is the model's input data, built without "
        "autograd (detach() them first)");
  }
  const auto len = lengths.to(torch::kCPU, torch::kLong).contiguous();
  const int64_t* len_data = len.data_ptr<int64_t>();
  for (int64_t b = 0; b < B; ++b) {
    if (len_data[b] < 1 || len_data[b] > N)
      throw std::invalid_argument("lengths must lie in [1, N]");
  }
  const auto dtype = poses.scalar_type();
  const auto cpu_poses =
      (dtype == torch::kDouble ? poses.to(torch::kCPU) : poses.to(torch::kCPU, torch::kFloat))
          .contiguous();
  const auto mask = keymask.to(torch::kCPU, torch::kBool).contiguous();
  const auto real = torch::TensorOptions().dtype(cpu_poses.scalar_type());
  const auto index = torch::TensorOptions().dtype(torch::kLong);
  MaskedBatch out;
  out.keymask = torch::empty({B, N}, torch::kBool);
  out.valid = torch::empty({B, N}, torch::kBool);
  out.lengths = len;
  out.prev_index = torch::empty({B, N}, index);
  out.next_index = torch::empty({B, N}, index);
  out.w = torch::empty({B, N}, real);
  out.p_prev = torch::empty({B, N, D}, real);
  out.p_next = torch::empty({B, N, D}, real);
  out.s0 = torch::empty({B, N, D + 1}, real);
  if (cpu_poses.scalar_type() == torch::kDouble) {
    fill_masked<double>(cpu_poses, mask.data_ptr<bool>(), len_data, out);
  } else {
    fill_masked<float>(cpu_poses, mask.data_ptr<bool>(), len_data, out);
  }
  if (dtype != cpu_poses.scalar_type() || !poses.device().is_cpu()) {
    for (auto* t : {&out.w, &out.p_prev, &out.p_next, &out.s0}) *t = t->to(poses.device(), dtype);
    for (auto* t : {&out.keymask, &out.valid, &out.lengths, &out.prev_index, &out.next_index}) {
      *t = t->to(poses.device());
    }
  }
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

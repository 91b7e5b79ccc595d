#include "aislib/rig/keypose_spline.h"

#include <torch/torch.h>

#include <stdexcept>

namespace aislib::rig {
namespace {

void check_batch(const MaskedBatch& batch) {
  if (!batch.p_prev.defined() || batch.p_prev.dim() != 3 || !batch.p_next.defined() ||
      !batch.w.defined()) {
    throw std::invalid_argument("spline: the masked batch needs p_prev, p_next [B, N, D] and w");
  }
}

torch::Tensor gather_frames(const torch::Tensor& x, const torch::Tensor& index) {
  return x.gather(1, index.unsqueeze(-1).expand({x.size(0), x.size(1), x.size(2)}));
}

/// Frames that are keyposes or padding: l(t) == r(t).
torch::Tensor held(const MaskedBatch& batch) {
  return (batch.prev_index == batch.next_index).unsqueeze(-1);
}

}  // namespace

torch::Tensor keypose_spline(const MaskedBatch& batch, const SplineOptions& options) {
  check_batch(batch);
  const auto& p = batch.p_prev;  // at a keypose k, p_prev[k] = p_k
  const int64_t B = p.size(0), N = p.size(1);
  auto t = torch::arange(N, batch.prev_index.options()).unsqueeze(0).expand({B, N});
  auto last = (batch.lengths.to(t.device()) - 1).unsqueeze(1);
  // For every frame taken as a keypose k: its neighbouring keys a = l(k-1) and c = r(k+1).
  auto a = torch::cat({batch.prev_index.narrow(1, 0, 1), batch.prev_index.narrow(1, 0, N - 1)}, 1);
  auto c =
      torch::cat({batch.next_index.narrow(1, 1, N - 1), batch.next_index.narrow(1, N - 1, 1)}, 1);
  a = torch::where(t == 0, t, a);
  c = torch::where(t >= last, t, c);
  auto first_key = (a == t).unsqueeze(-1);
  auto last_key = (c == t).unsqueeze(-1);
  auto va = gather_frames(p, a), vc = gather_frames(p, c);
  auto span = [&](const torch::Tensor& x) {
    return x.clamp_min(1).to(p.scalar_type()).unsqueeze(-1);
  };
  auto dl = (p - va) / span(t - a);  // secant to the previous key
  auto dr = (vc - p) / span(c - t);  // secant to the next key
  auto smooth = (vc - va) / span(c - a);
  torch::Tensor m;
  if (options.tangents == TangentMode::kAuto) {
    auto bound = 3 * torch::minimum(dl.abs(), dr.abs());
    auto limited = smooth.sign() * torch::minimum(smooth.abs(), bound);
    m = torch::where(dl * dr > 0, limited, torch::zeros_like(smooth));
    m = torch::where(first_key | last_key, torch::zeros_like(m), m);
  } else if (options.tangents == TangentMode::kIncoming) {
    m = torch::where(first_key & ~last_key, dr, dl);
    m = torch::where(first_key & last_key, torch::zeros_like(m), m);
  } else {
    const double tol = options.clamp_tolerance;
    m = torch::where((p - va).abs() <= tol, dl, torch::where((vc - p).abs() <= tol, dr, smooth));
    m = torch::where(first_key, dr, torch::where(last_key, dl, m));
    m = torch::where(first_key & last_key, torch::zeros_like(m), m);
  }
  // Hermite segment between l(t) and r(t), s = w_t, tangents scaled by the segment length h.
  auto l = batch.prev_index, r = batch.next_index;
  auto h = (r - l).to(p.scalar_type()).unsqueeze(-1);
  auto s = batch.w.to(p.scalar_type()).unsqueeze(-1);
  auto s2 = s * s, s3 = s2 * s;
  auto h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  auto out = h00 * batch.p_prev + h10 * h * gather_frames(m, l) + h01 * batch.p_next +
             h11 * h * gather_frames(m, r);
  return torch::where(held(batch), batch.p_prev, out);
}

}  // namespace aislib::rig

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

/// Blender's handle length factor for automatic handles (calchandleNurb_intern).
constexpr double kBlenderHandleFactor = 2.5614;

/// The Bezier segments of TangentMode::kBlender. Per frame taken as a key k: its neighbouring
/// keys a <= k <= c (a == k at the first key, c == k at the last), the values there and the
/// secants dl, dr; then the segment l(t) -> r(t) of every in-between frame t.
torch::Tensor blender_spline(const MaskedBatch& batch, const torch::Tensor& t,
                             const torch::Tensor& a, const torch::Tensor& c,
                             const torch::Tensor& va, const torch::Tensor& vc,
                             const torch::Tensor& dl, const torch::Tensor& dr) {
  const auto& p = batch.p_prev;
  const auto dtype = p.scalar_type();
  auto first_key = a == t, last_key = c == t;
  // Handle x-extents: an end key mirrors its only neighbour; a one-key window keeps unit handles.
  auto len_a = torch::where(first_key, c - t, t - a).to(dtype);
  auto len_b = torch::where(last_key, t - a, c - t).to(dtype);
  len_a = torch::where(len_a > 0, len_a, torch::ones_like(len_a));
  len_b = torch::where(len_b > 0, len_b, torch::ones_like(len_b));
  auto xl = torch::minimum(len_a, 5 * len_b) / kBlenderHandleFactor;  // [B, N]
  auto xr = torch::minimum(len_b, 5 * len_a) / kBlenderHandleFactor;
  auto xl3 = xl.unsqueeze(-1), xr3 = xr.unsqueeze(-1);
  auto m = (dl + dr) / 2;
  // AUTO_CLAMPED: a handle may not pass its neighbouring key's value; the other one re-aligns.
  auto rise_in = p - va, rise_out = vc - p;
  auto left = torch::where(rise_in >= 0, m * xl3 > rise_in, m * xl3 < rise_in);
  auto right = torch::where(rise_out >= 0, m * xr3 > rise_out, m * xr3 < rise_out);
  m = torch::where(left, rise_in / xl3, torch::where(right, rise_out / xr3, m));
  auto flat = (dl * dr <= 0) | (first_key | last_key).unsqueeze(-1);
  m = torch::where(flat, torch::zeros_like(m), m);

  // Segment l -> r: x control points 0, xr(l), h - xl(r), h; y: p_l, p_l + m_l xr(l),
  // p_r - m_r xl(r), p_r. x(u) is monotone (each x-extent is at most h / 2.5614), so bisection
  // finds the u whose x is the frame.
  auto l = batch.prev_index, r = batch.next_index;
  auto h = (r - l).to(dtype);
  auto x1 = xr.gather(1, l), x2 = h - xl.gather(1, r);
  auto target = batch.w.to(dtype) * h;
  auto lo = torch::zeros_like(target), hi = torch::ones_like(target);
  for (int i = 0; i < 40; ++i) {
    auto mid = (lo + hi) / 2, rest = 1 - mid;
    auto x = 3 * rest * rest * mid * x1 + 3 * rest * mid * mid * x2 + mid * mid * mid * h;
    auto below = x < target;
    lo = torch::where(below, mid, lo);
    hi = torch::where(below, hi, mid);
  }
  auto u = ((lo + hi) / 2).unsqueeze(-1);
  auto v = 1 - u;
  auto y1 = batch.p_prev + gather_frames(m, l) * x1.unsqueeze(-1);
  auto y2 = batch.p_next - gather_frames(m, r) * xl.gather(1, r).unsqueeze(-1);
  auto out =
      v * v * v * batch.p_prev + 3 * v * v * u * y1 + 3 * v * u * u * y2 + u * u * u * batch.p_next;
  return torch::where(held(batch), batch.p_prev, out);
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
  if (options.tangents == TangentMode::kBlender) {
    return blender_spline(batch, t, a, c, va, vc, dl, dr);
  }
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

const std::vector<TangentMode>& tangent_modes() {
  static const std::vector<TangentMode> modes = {TangentMode::kAuto, TangentMode::kClamped,
                                                 TangentMode::kIncoming, TangentMode::kBlender};
  return modes;
}

const char* to_string(TangentMode mode) {
  switch (mode) {
    case TangentMode::kAuto:
      return "auto";
    case TangentMode::kClamped:
      return "clamped";
    case TangentMode::kIncoming:
      return "incoming";
    case TangentMode::kBlender:
      return "blender";
  }
  return "?";
}

std::optional<TangentMode> parse_tangent_mode(const std::string& name) {
  for (auto mode : tangent_modes()) {
    if (name == to_string(mode)) return mode;
  }
  return std::nullopt;
}

std::string spline_name(TangentMode mode) {
  return mode == TangentMode::kAuto ? "spline" : std::string("spline_") + to_string(mode);
}

std::optional<TangentMode> parse_spline_name(const std::string& name) {
  for (auto mode : tangent_modes()) {
    if (name == spline_name(mode)) return mode;
  }
  return std::nullopt;
}

}  // namespace aislib::rig

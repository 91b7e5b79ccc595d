#include "aislib/eval/baselines.h"

#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <map>
#include <stdexcept>

#include "aislib/geometry/rotations.h"

namespace aislib::eval {
namespace {

void check_batch(const rig::MaskedBatch& batch) {
  if (!batch.p_prev.defined() || batch.p_prev.dim() != 3 || !batch.p_next.defined() ||
      !batch.w.defined()) {
    throw std::invalid_argument("baseline: the masked batch needs p_prev, p_next [B, N, D] and w");
  }
}

/// w as [B, N, 1] in the poses' dtype.
torch::Tensor weight(const rig::MaskedBatch& batch) {
  return batch.w.to(batch.p_prev.scalar_type()).unsqueeze(-1);
}

/// Frames that are keyposes or padding: l(t) == r(t), where every baseline returns p_prev.
torch::Tensor held(const rig::MaskedBatch& batch) {
  return (batch.prev_index == batch.next_index).unsqueeze(-1);
}

torch::Tensor gather_frames(const torch::Tensor& x, const torch::Tensor& index) {
  return x.gather(1, index.unsqueeze(-1).expand({x.size(0), x.size(1), x.size(2)}));
}

}  // namespace

torch::Tensor zero_velocity(const rig::MaskedBatch& batch) {
  check_batch(batch);
  return batch.p_prev.clone();
}

torch::Tensor linear(const rig::MaskedBatch& batch) {
  check_batch(batch);
  auto w = weight(batch);
  return torch::where(held(batch), batch.p_prev, (1 - w) * batch.p_prev + w * batch.p_next);
}

torch::Tensor slerp(const rig::MaskedBatch& batch, const rig::RigSchema& schema) {
  check_batch(batch);
  const int64_t D = batch.p_prev.size(2);
  if (schema.pose_dim() != D) {
    throw std::invalid_argument("slerp: the schema has pose_dim " +
                                std::to_string(schema.pose_dim()) +
                                " but the batch has D = " + std::to_string(D));
  }
  auto out = linear(batch);
  const auto offsets = schema.rotation_offsets();
  if (offsets.empty()) return out;
  std::vector<int64_t> slots;
  for (int o : offsets) {
    for (int k = 0; k < 6; ++k) slots.push_back(o + k);
  }
  auto index = torch::tensor(slots, torch::kLong).to(batch.p_prev.device());
  const int64_t B = batch.p_prev.size(0), N = batch.p_prev.size(1);
  const int64_t R = static_cast<int64_t>(offsets.size());
  auto block = [&](const torch::Tensor& p) { return p.index_select(2, index).view({B, N, R, 6}); };
  auto q0 = geometry::sixd_to_quat(block(batch.p_prev));
  auto q1 = geometry::sixd_to_quat(block(batch.p_next));
  auto w = weight(batch).unsqueeze(-1).expand({B, N, R, 1});
  auto rot = geometry::quat_to_sixd(geometry::quat_slerp(q0, q1, w)).reshape({B, N, R * 6});
  // Keyposes and padding keep their exact input values (no 6D round trip).
  rot = torch::where(held(batch), batch.p_prev.index_select(2, index), rot.to(out.scalar_type()));
  return out.index_copy(2, index, rot);
}

torch::Tensor spline(const rig::MaskedBatch& batch, const SplineOptions& options) {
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

namespace {

struct Entry {
  std::string name;
  Predictor predictor;
};

const std::vector<Entry>& registry() {
  static const std::vector<Entry> entries = {
      {"zero_velocity",
       [](const rig::MaskedBatch& b, const rig::RigSchema&) { return zero_velocity(b); }},
      {"linear", [](const rig::MaskedBatch& b, const rig::RigSchema&) { return linear(b); }},
      {"slerp", [](const rig::MaskedBatch& b, const rig::RigSchema& s) { return slerp(b, s); }},
      {"spline", [](const rig::MaskedBatch& b, const rig::RigSchema&) { return spline(b); }},
      {"spline_clamped",
       [](const rig::MaskedBatch& b, const rig::RigSchema&) {
         return spline(b, SplineOptions{TangentMode::kClamped});
       }},
  };
  return entries;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return s;
}

}  // namespace

Predictor make_baseline(const std::string& name) {
  std::string key = lower(name);
  if (key == "step") key = "zero_velocity";
  for (const auto& e : registry()) {
    if (e.name == key) return e.predictor;
  }
  std::string known;
  for (const auto& e : registry()) known += (known.empty() ? "" : ", ") + e.name;
  throw std::invalid_argument("unknown baseline '" + name + "' (known: " + known + ", step)");
}

std::vector<std::string> baseline_names() {
  std::vector<std::string> names;
  for (const auto& e : registry()) names.push_back(e.name);
  return names;
}

}  // namespace aislib::eval

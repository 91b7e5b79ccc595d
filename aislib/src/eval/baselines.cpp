#include "aislib/eval/baselines.h"

#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <map>
#include <stdexcept>

#include "aislib/geometry/rotations.h"
#include "aislib/rig/keypose_spline.h"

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
  return rig::keypose_spline(batch, options);
}

namespace {

struct Entry {
  std::string name;
  Predictor predictor;
};

const std::vector<Entry>& registry() {
  static const std::vector<Entry> entries = [] {
    std::vector<Entry> e = {
        {"zero_velocity",
         [](const rig::MaskedBatch& b, const rig::RigSchema&) { return zero_velocity(b); }},
        {"linear", [](const rig::MaskedBatch& b, const rig::RigSchema&) { return linear(b); }},
        {"slerp", [](const rig::MaskedBatch& b, const rig::RigSchema& s) { return slerp(b, s); }},
    };
    // One spline per tangent mode, named as the heads' interpolation paths name them.
    for (auto mode : rig::tangent_modes()) {
      e.push_back(
          {rig::spline_name(mode), [mode](const rig::MaskedBatch& b, const rig::RigSchema&) {
             return spline(b, SplineOptions{mode});
           }});
    }
    return e;
  }();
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

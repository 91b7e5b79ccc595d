#include "aislib/models/slerp_offset_head.h"

#include "aislib/geometry/rotations.h"

namespace aislib::models {

torch::Tensor slerp_keyposes(const torch::Tensor& p_prev, const torch::Tensor& p_next,
                             const torch::Tensor& w, const PoseLayout& layout) {
  auto out = lerp_keyposes(p_prev, p_next, w.unsqueeze(-1));
  const int64_t r = static_cast<int64_t>(layout.rotation_offsets.size());
  if (r == 0) return out;
  std::vector<int64_t> slots;
  slots.reserve(6 * r);
  for (int64_t offset : layout.rotation_offsets) {
    for (int64_t i = 0; i < 6; ++i) slots.push_back(offset + i);
  }
  auto index = torch::tensor(slots, torch::TensorOptions().dtype(torch::kLong)).to(p_prev.device());
  auto blocks = [&](const torch::Tensor& p) {
    auto shape = p.sizes().vec();
    shape.back() = r;
    shape.push_back(6);
    return p.index_select(-1, index).reshape(shape);  // [B, N, R, 6]
  };
  auto q0 = geometry::sixd_to_quat(blocks(p_prev));
  auto q1 = geometry::sixd_to_quat(blocks(p_next));
  auto q = geometry::quat_slerp(q0, q1, w.unsqueeze(-1).unsqueeze(-1));  // t [B, N, 1, 1]
  auto sixd = geometry::quat_to_sixd(q).flatten(-2);                     // [B, N, 6R]
  return out.index_copy(-1, index, sixd.to(out.scalar_type()));
}

SlerpOffsetHeadImpl::SlerpOffsetHeadImpl(const HeadOptions& options_) : options(options_) {
  options.layout().validate();
  mlp_offset = register_module("mlp_offset", Mlp(head_mlp_options(options)));
}

ModelOutput SlerpOffsetHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  out.p_interp = slerp_keyposes(batch.p_prev, batch.p_next, batch.w, options.layout());
  out.p_synth = mlp_offset->forward(h);
  out.p_pred = out.p_interp + out.p_synth;
  return out;
}

}  // namespace aislib::models

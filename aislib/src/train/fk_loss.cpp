#include "aislib/train/fk_loss.h"

#include <torch/torch.h>

#include <algorithm>

#include "aislib/core/error.h"
#include "aislib/geometry/rotations.h"

namespace aislib::train {

FkLayout FkLayout::from(const rig::Skeleton& skeleton, const rig::RigSchema& schema) {
  FkLayout layout;
  layout.parents = skeleton.parents;
  layout.offsets = skeleton.offsets.to(torch::kFloat);
  for (const auto& name : skeleton.joint_names) {
    const int c = schema.find_controller(name);
    int64_t rotation = -1, translation = -1;
    if (c >= 0) {
      for (const auto& slice : schema.slices()) {
        if (slice.controller != c) continue;
        if (slice.kind == rig::AttributeKind::kRotation) rotation = slice.offset;
        if (slice.kind == rig::AttributeKind::kTranslation) translation = slice.offset;
      }
    }
    layout.rotation_slot.push_back(rotation);
    layout.translation_slot.push_back(translation);
  }
  if (std::none_of(layout.rotation_slot.begin(), layout.rotation_slot.end(), [](int64_t s) { return s >= 0; })) {
    throw core::DataError("FK loss: no joint of the skeleton has a rotation in the rig");
  }
  return layout;
}

torch::Tensor fk_positions(const torch::Tensor& pose, const FkLayout& layout) {
  const int64_t J = layout.joints();
  const auto lead = pose.sizes().slice(0, pose.dim() - 1).vec();
  auto offsets = layout.offsets.to(pose.options());
  std::vector<torch::Tensor> rotation(J), position(J);
  auto shape = lead;
  shape.push_back(3);
  shape.push_back(3);
  const auto identity = torch::eye(3, pose.options()).expand(shape);
  for (int64_t j = 0; j < J; ++j) {
    const auto local = layout.rotation_slot[j] >= 0
                           ? geometry::sixd_to_matrix(pose.narrow(-1, layout.rotation_slot[j], 6))
                           : identity;
    const auto offset = layout.translation_slot[j] >= 0 ? pose.narrow(-1, layout.translation_slot[j], 3)
                                                        : offsets[j].expand_as(pose.narrow(-1, 0, 3));
    const int64_t p = layout.parents[j];
    if (p < 0) {
      rotation[j] = local;
      position[j] = offset;
    } else {
      rotation[j] = torch::matmul(rotation[p], local);
      position[j] = position[p] + torch::matmul(rotation[p], offset.unsqueeze(-1)).squeeze(-1);
    }
  }
  return torch::stack(position, -2);
}

torch::Tensor fk_position_l1(const torch::Tensor& pred, const torch::Tensor& gt, const FkLayout& layout,
                             const torch::Tensor& position_std, const torch::Tensor& frame_mask,
                             LossReduction reduction) {
  const auto p = fk_positions(pred, layout).flatten(-2);
  const auto g = fk_positions(gt, layout).flatten(-2);
  // Summed over coordinates as the pose loss sums over pose slots, so that weight 1 makes the two
  // terms comparable.
  const auto per_frame = ((p - g).abs() / position_std.to(pred.options())).sum(-1);  // [B, N]
  return reduce_frames(per_frame, frame_mask, reduction);
}

torch::Tensor fk_position_std(const std::vector<torch::Tensor>& poses, const FkLayout& layout) {
  std::vector<torch::Tensor> positions;
  torch::NoGradGuard no_grad;
  for (const auto& pose : poses) positions.push_back(fk_positions(pose.to(torch::kFloat), layout).flatten(-2));
  const auto all = torch::cat(positions, 0).to(torch::kDouble);
  auto std = all.std(0, /*unbiased=*/false);
  std = torch::maximum(std, 0.01 * std.max());
  return std.to(torch::kFloat);
}

}  // namespace aislib::train

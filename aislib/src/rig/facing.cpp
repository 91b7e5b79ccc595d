#include "aislib/rig/facing.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "aislib/core/error.h"
#include "aislib/geometry/rotations.h"

namespace aislib::rig {

torch::Tensor face_root_forward(const torch::Tensor& pose, const RigSchema& schema, int root_controller,
                                int64_t frame) {
  if (pose.dim() != 2) throw std::invalid_argument("face_root_forward: pose must be [N, D]");
  if (root_controller < 0) throw core::DataError("cannot turn the root to face +X: the rig has no root controller");
  const auto& ctrl = schema.controllers().at(root_controller);
  const PoseSlice* rotation = nullptr;
  for (const auto& a : ctrl.attributes) {
    if (a.kind == AttributeKind::kRotation) rotation = &schema.slice(ctrl.name, a.name);
  }
  if (!rotation) {
    throw core::DataError("cannot turn the root to face +X: the root controller '" + ctrl.name + "' has no rotation");
  }
  auto out = pose.to(torch::kDouble);  // a copy: pose is float32 in the pipeline
  if (pose.scalar_type() == torch::kDouble) out = out.clone();
  const int64_t f = std::clamp<int64_t>(frame, 0, pose.size(0) - 1);
  auto R = geometry::sixd_to_matrix(out.narrow(1, rotation->offset, rotation->width));  // [N, 3, 3]
  const auto forward = R[f].select(1, 1);  // R e_y
  const double fx = forward[0].item<double>(), fz = forward[2].item<double>();
  const double norm = std::hypot(fx, fz);
  if (norm < 1e-9) return out.to(pose.scalar_type());
  // The turn about Y taking (fx, 0, fz)/norm onto +X.
  const auto turn = torch::tensor({fx / norm, 0.0, fz / norm, 0.0, 1.0, 0.0, -fz / norm, 0.0, fx / norm},
                                  torch::kDouble)
                        .view({3, 3});
  out.narrow(1, rotation->offset, rotation->width).copy_(geometry::matrix_to_sixd(torch::matmul(turn, R)));
  for (const auto& a : ctrl.attributes) {
    if (a.kind != AttributeKind::kTranslation) continue;
    auto t = out.narrow(1, schema.slice(ctrl.name, a.name).offset, 3);
    t.copy_(torch::matmul(t, turn.t()));
  }
  return out.to(pose.scalar_type());
}

}  // namespace aislib::rig

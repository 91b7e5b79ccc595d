#include "aislib/rig/mirror.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <limits>

#include "aislib/core/error.h"
#include "aislib/geometry/rotations.h"

namespace aislib::rig {
namespace {

int parse_axis(const std::string& axis, const char* what) {
  if (axis == "x") return 0;
  if (axis == "y") return 1;
  if (axis == "z") return 2;
  throw core::Error(core::ErrorClass::kConfig, fmt::format("mirror {} must be x, y or z (got '{}')", what, axis));
}

torch::Tensor reflection(int axis) {
  auto m = torch::eye(3, torch::kDouble);
  m[axis][axis] = -1.0;
  return m;
}

}  // namespace

std::vector<int64_t> mirror_partners(const std::vector<std::string>& names, const MirrorOptions& options) {
  std::vector<int64_t> partners(names.size());
  for (size_t j = 0; j < names.size(); ++j) {
    partners[j] = static_cast<int64_t>(j);
    for (const auto& [left, right] : options.name_pairs) {
      std::string other;
      for (const auto& [from, to] : {std::pair{left, right}, std::pair{right, left}}) {
        const auto at = names[j].find(from);
        if (at != std::string::npos) {
          other = names[j];
          other.replace(at, from.size(), to);
          break;
        }
      }
      if (other.empty()) continue;
      const auto it = std::find(names.begin(), names.end(), other);
      if (it != names.end()) {
        partners[j] = it - names.begin();
        break;
      }
    }
  }
  return partners;
}

std::pair<int, double> mirror_local_axis(const Skeleton& sk, const std::vector<int64_t>& partners) {
  int best = -1;
  double best_error = std::numeric_limits<double>::infinity(), best_max = 0;
  // Roots are left out: their offset is replaced by the root translation.
  std::vector<int64_t> joints;
  for (size_t j = 0; j < sk.parents.size(); ++j) {
    if (sk.parents[j] >= 0) joints.push_back(static_cast<int64_t>(j));
  }
  std::vector<int64_t> wanted_rows;
  for (int64_t j : joints) wanted_rows.push_back(partners[j]);
  const auto own = sk.offsets.index_select(0, torch::tensor(joints, torch::kLong));
  const auto wanted = sk.offsets.index_select(0, torch::tensor(wanted_rows, torch::kLong));
  for (int axis = 0; axis < 3; ++axis) {
    const auto reflected = torch::matmul(own, reflection(axis));  // rows o_j^T M (M symmetric)
    const auto diff = (reflected - wanted).norm(2, 1);
    const double total = diff.sum().item<double>();
    if (total < best_error) {
      best_error = total;
      best = axis;
      best_max = diff.max().item<double>();
    }
  }
  return {best, best_max};
}

Clip mirror_clip(const Clip& clip, const MirrorOptions& options) {
  if (!clip.skeleton) {
    throw core::DataError("cannot mirror clip '" + clip.name + "': mirroring needs a skeleton (BVH clips)");
  }
  const auto& sk = *clip.skeleton;
  const auto partners = mirror_partners(sk.joint_names, options);
  if (std::all_of(partners.begin(), partners.end(), [j = int64_t{0}](int64_t p) mutable { return p == j++; })) {
    throw core::DataError("cannot mirror clip '" + clip.name + "': no joint has a left/right partner by name");
  }
  const int world = parse_axis(options.world_axis, "world_axis");
  const int local = options.local_axis == "auto" ? mirror_local_axis(sk, partners).first
                                                 : parse_axis(options.local_axis, "local_axis");
  const auto W = reflection(world), M = reflection(local);

  Clip out = clip;
  out.name = clip.name + "_mirror";
  const auto pose = clip.pose.to(torch::kDouble);
  auto mirrored = pose.clone();
  const auto& controllers = clip.schema.controllers();
  auto joint_of = [&](const std::string& name) -> int64_t {
    const auto it = std::find(sk.joint_names.begin(), sk.joint_names.end(), name);
    return it == sk.joint_names.end() ? -1 : it - sk.joint_names.begin();
  };
  for (const auto& slice : clip.schema.slices()) {
    const auto& ctrl = controllers[slice.controller];
    const auto& attribute = ctrl.attributes[slice.attribute];
    const int64_t j = joint_of(ctrl.name);
    const std::string partner_name = j >= 0 ? sk.joint_names[partners[j]] : ctrl.name;
    const auto& source = clip.schema.slice(partner_name, attribute.name);
    const auto src = pose.narrow(1, source.offset, source.width);
    const bool top = j < 0 || sk.parents[j] < 0;  // in world coordinates
    torch::Tensor value;
    switch (slice.kind) {
      case AttributeKind::kRotation:
        value = geometry::matrix_to_sixd(torch::matmul(torch::matmul(top ? W : M, geometry::sixd_to_matrix(src)), M));
        break;
      case AttributeKind::kTranslation:
        value = torch::matmul(src, top ? W : M);
        break;
      default:
        value = src;  // scales and scalars have no handedness
        break;
    }
    mirrored.narrow(1, slice.offset, slice.width).copy_(value);
  }
  out.pose = mirrored.to(clip.pose.scalar_type());
  if (clip.discrete.defined() && clip.discrete.numel() > 0) {
    // Discrete slots of partner controllers are exchanged too.
    auto discrete = clip.discrete.clone();
    for (const auto& slot : clip.schema.discrete_slots()) {
      const auto& ctrl = controllers[slot.controller];
      const int64_t j = joint_of(ctrl.name);
      if (j < 0 || partners[j] == j) continue;
      const int pc = clip.schema.find_controller(sk.joint_names[partners[j]]);
      for (const auto& other : clip.schema.discrete_slots()) {
        if (other.controller == pc && controllers[pc].attributes[other.attribute].name ==
                                          ctrl.attributes[slot.attribute].name) {
          discrete.select(1, slot.index).copy_(clip.discrete.select(1, other.index));
        }
      }
    }
    out.discrete = discrete;
  }
  Skeleton msk = sk;
  msk.offsets = torch::matmul(sk.offsets.index_select(0, torch::tensor(partners, torch::kLong)), M);
  for (size_t j = 0; j < msk.header.joints.size() && j < partners.size(); ++j) {
    const auto& from = sk.header.joints[static_cast<size_t>(partners[j])];
    auto& joint = msk.header.joints[j];
    for (int a = 0; a < 3; ++a) {
      const double sign = a == local ? -1.0 : 1.0;
      joint.offset[a] = sign * from.offset[a];
      joint.end_site[a] = sign * from.end_site[a];
    }
  }
  out.skeleton = std::move(msk);
  return out;
}

}  // namespace aislib::rig

#pragma once
// Left/right mirroring of skeleton clips: the data augmentation of the LaFAN1 literature. The
// mirrored motion is the original seen in a mirror: world positions are reflected by W (across
// the plane normal to `world_axis`), every joint's local frame by M (along `local_axis`, the
// skeleton's own left/right axis), and every joint takes its left/right partner's data:
//   R'_j = M R_{partner(j)} M  (root: W R_root M),   t'_root = W t_root,   offsets' = M o_{partner}
// so that FK of the mirrored clip equals the reflected FK of the original with left and right
// exchanged, and mirroring twice gives the clip back.

#include <string>
#include <utility>
#include <vector>

#include "aislib/rig/clip.h"

namespace aislib::rig {

struct MirrorOptions {
  /// World axis the mirror plane is normal to: "x", "y" or "z" (any reflection of the whole scene
  /// is a valid mirrored motion; choose one across the ground's horizontal axes).
  std::string world_axis = "x";
  /// Axis of the joints' local frames that points left/right: "x", "y", "z", or "auto" (the axis
  /// whose reflection maps the left joints' offsets best onto their right partners').
  std::string local_axis = "auto";
  /// Substring pairs that name left/right partners ("LeftArm" / "RightArm", "hand.L" / "hand.R").
  std::vector<std::pair<std::string, std::string>> name_pairs = {
      {"Left", "Right"}, {".L", ".R"}, {"_L", "_R"}, {"_l", "_r"}, {"left", "right"}};
};

/// partner[j]: the joint whose name is j's with one left/right substring exchanged, or j itself
/// when no pair matches or the partner does not exist.
std::vector<int64_t> mirror_partners(const std::vector<std::string>& names, const MirrorOptions& options = {});

/// The local axis (0, 1, 2) whose reflection best maps offsets onto their partners' (the "auto"
/// choice), and the largest mismatch left, in offset units.
std::pair<int, double> mirror_local_axis(const Skeleton& skeleton, const std::vector<int64_t>& partners);

/// The mirrored clip, named "<name>_mirror". Needs a skeleton (BVH clips); throws DataError
/// otherwise, or when the rig has attributes mirroring cannot map (scales and scalars are kept
/// as they are, exchanged with their partner's).
Clip mirror_clip(const Clip& clip, const MirrorOptions& options = {});

}  // namespace aislib::rig

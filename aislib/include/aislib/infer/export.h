#pragma once
// Writing an in-betweening result in the animators' formats: BVH, Blender F-curves (*.keys.json)
// and Maya .anim curves. Rotations come back as Euler angles (or quaternions for quaternion
// curves) in the rig's order, kept continuous over time; keyposes keep the input's exact values.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "aislib/infer/inbetween.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "aislib/io/maya_anim.h"

namespace aislib::infer {

/// The equivalent of the Euler triple `angles` (degrees) nearest to `reference`: each angle
/// shifted by a multiple of 360°, and, with `both_solutions` (three rotation axes), also the
/// other solution (a0+180, 180-a1, a2+180) of the same rotation; the one with the smaller L1
/// distance to the reference wins.
std::array<double, 3> unwrap_euler_degrees(const std::array<double, 3>& angles,
                                           const std::array<double, 3>& reference,
                                           bool both_solutions = true);

/// The result as BVH in the skeleton's channels (degrees). With `input` (the source BVH), the
/// keypose rows are that file's rows byte for byte; every other frame's rotations are unwrapped to
/// the nearest equivalent of the previous frame (no flips). Throws DataError without a skeleton.
io::BvhClip result_to_bvh(const InferResult& result, const io::BvhClip* input = nullptr);

struct ExportOptions {
  /// Keys only where synthesis dominates (synthesis_frames with beta_threshold) plus the
  /// keyposes, instead of a key on every frame.
  bool keys_only = false;
  double beta_threshold = 0.5;
};

/// The result as F-curves, one per animated channel: location, rotation_quaternion (or
/// rotation_euler where `input` animates that bone so), scale, custom properties; discrete
/// attributes as CONSTANT curves. Dense: a LINEAR key on every frame. Keys-only: BEZIER keys with
/// Catmull-Rom handles. With `input` (the source curves): name, fps, frame range and groups come
/// from it, and keypose values are the input curves' values at those frames.
io::CurveClip result_to_curves(const InferResult& result, const io::CurveClip* input = nullptr,
                               const ExportOptions& options = {});

/// The result as Maya .anim curves: translate/rotate/scale X,Y,Z and scalar attributes per
/// controller. Rotations in degrees for Maya's default rotate order xyz (R = Rz Ry Rx; a BVH
/// joint with channels "Zrotation Yrotation Xrotation" is that order, and then its keypose values
/// are the BVH's exactly). Discrete attributes are stepped. Keys-only marks the added keys as
/// breakdowns. `linear_unit` names the translation unit ("cm" for LaFAN1, "m" for Blender rigs).
io::AnimFile result_to_anim(const InferResult& result, const io::BvhClip* input = nullptr,
                            const ExportOptions& options = {},
                            const std::string& linear_unit = "cm");

}  // namespace aislib::infer

#pragma once
// A cubic Hermite spline through a masked batch's keyposes: the spline baseline (eval/baselines.h)
// and the spline interpolation path of the learned heads (models/head.h) share it.

#include <torch/types.h>

#include <optional>
#include <string>
#include <vector>

#include "aislib/rig/masking.h"

namespace aislib::rig {

/// Tangents of the spline, in the manner of Maya's tangent types.
enum class TangentMode {
  /// Maya "auto": the smooth (Catmull-Rom) slope (p_next_key - p_prev_key) / (k_next - k_prev),
  /// flat at local extrema and at the first and last keys, and limited to 3× the smaller
  /// neighbouring secant slope so that no segment overshoots its keys (Fritsch–Carlson bound).
  kAuto,
  /// Maya "clamped": the smooth slope, except where a key's value is within `clamp_tolerance` of
  /// a neighbouring key's value, where the tangent is linear towards that neighbour (the secant,
  /// ~flat); end keys take the secant to their only neighbour. May overshoot.
  kClamped,
  /// The incoming secant: each key's tangent is the slope from its previous key, the velocity the
  /// motion arrives with (the first key takes the slope to the next). After dense keys, as the
  /// LaFAN1 benchmark's 10 context frames, a transition leaves its last context frame at that
  /// frame's velocity and reaches the target along the transition's own secant.
  kIncoming,
  /// Blender's AUTO_CLAMPED Bézier handles (F-curves, no smoothing), the default of a key set in
  /// Blender: the handle slope is the mean of the two secants, each handle's x-extent is its
  /// segment (at most 5× the other one) / 2.5614; flat at local extrema and at the first and last
  /// keys (constant extrapolation); a handle that would pass its neighbouring key's value is
  /// clamped to it and the other handle re-aligned. The segment is the 2-D cubic Bézier in
  /// (frame, value), solved for the frame.
  kBlender,
};

/// "auto", "clamped", "incoming", "blender".
const char* to_string(TangentMode mode);
/// The mode that to_string names `name`; std::nullopt for any other name.
std::optional<TangentMode> parse_tangent_mode(const std::string& name);
/// Every mode, in declaration order.
const std::vector<TangentMode>& tangent_modes();
/// The spline's name as the baselines and the heads' interpolation paths give it: "spline" for
/// kAuto, else "spline_" + to_string(mode).
std::string spline_name(TangentMode mode);
/// The mode whose spline_name is `name`; std::nullopt for any other name.
std::optional<TangentMode> parse_spline_name(const std::string& name);

struct SplineOptions {
  TangentMode tangents = TangentMode::kAuto;
  /// kClamped: values closer than this (in pose space units) count as "very close".
  double clamp_tolerance = 1e-3;
};

/// Cubic Hermite spline through the keyposes of `batch`, every slot of p independently, with
/// tangents in slope per frame: [B, N, D], equal to p_prev at keyposes and on padding. Throws
/// std::invalid_argument when the batch lacks p_prev, p_next [B, N, D] or w.
torch::Tensor keypose_spline(const MaskedBatch& batch, const SplineOptions& options = {});

}  // namespace aislib::rig

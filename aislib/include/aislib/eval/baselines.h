#pragma once
// Classical in-betweening baselines behind the same signature as a model: a masked batch in,
// p_pred [B, N, D] out. They use only the input keyposes (s0 / p_prev / p_next of the batch), so
// they reproduce every keypose exactly. See docs/metrics.md.

#include <torch/types.h>

#include <functional>
#include <string>
#include <vector>

#include "aislib/rig/keypose_spline.h"
#include "aislib/rig/masking.h"
#include "aislib/rig/schema.h"

namespace aislib::eval {

/// Anything that in-betweens a masked batch: returns p_pred [B, N, D] in the batch's pose space
/// (normalised translations/scales, 6D rotations). The schema says where rotation blocks are.
using Predictor =
    std::function<torch::Tensor(const rig::MaskedBatch& batch, const rig::RigSchema& schema)>;

/// Step / zero velocity: every frame holds its previous keypose, p_pred[t] = p_{l(t)}.
torch::Tensor zero_velocity(const rig::MaskedBatch& batch);

/// Linear interpolation of every slot (rotations as raw 6D, the paper's "Linear6D"):
/// p_pred[t] = (1 - w_t) p_{l(t)} + w_t p_{r(t)}.
torch::Tensor linear(const rig::MaskedBatch& batch);

/// Linear on translations, scales and scalars; shortest-path quaternion SLERP on every 6D rotation
/// block of the schema (6D -> quaternion -> SLERP at w_t -> 6D). On LaFAN1 with keys at 9 and
/// 10+n this is the benchmark's "Interp" baseline (w_t = linspace(0, 1, n+2) without the ends).
torch::Tensor slerp(const rig::MaskedBatch& batch, const rig::RigSchema& schema);

/// The spline baseline's tangent modes and options (rig/keypose_spline.h).
using TangentMode = rig::TangentMode;
using SplineOptions = rig::SplineOptions;

/// Cubic Hermite spline through the keyposes, every slot independently (rotations as raw 6D, as
/// Maya splines rotation channels independently), with tangents in slope per frame
/// (rig::keypose_spline).
torch::Tensor spline(const rig::MaskedBatch& batch, const SplineOptions& options = {});

/// The baselines by name, case-insensitive: "zero_velocity" (alias "step"), "linear", "slerp",
/// "spline" (auto tangents), "spline_clamped", "spline_incoming", "spline_blender" (Blender's
/// AUTO_CLAMPED Bézier, the default of keys set in Blender). An unknown name throws std::invalid_argument
/// listing the known ones.
Predictor make_baseline(const std::string& name);
/// Canonical names, in registry order.
std::vector<std::string> baseline_names();

}  // namespace aislib::eval

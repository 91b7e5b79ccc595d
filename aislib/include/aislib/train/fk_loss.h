#pragma once
// A forward-kinematics position loss beside the pose loss (the LaFAN1 literature's global
// position term: Harvey et al. 2020, Δ-Interpolator, Qin et al.): the L1 distance between the
// global joint positions of the prediction and of the ground truth, each coordinate divided by
// its standard deviation over the training windows (as the benchmark's L2P divides), summed over
// the J*3 coordinates (as the pose loss sums over pose slots) and averaged over loss frames. Differentiable through the 6D -> rotation map. Not in the
// paper, whose loss is on the pose vector alone.

#include <torch/types.h>

#include <vector>

#include "aislib/rig/clip.h"
#include "aislib/rig/schema.h"
#include "aislib/train/loss.h"

namespace aislib::train {

/// How a rig's pose vector drives a skeleton.
struct FkLayout {
  std::vector<int64_t> parents;          ///< per joint, -1 for a root
  torch::Tensor offsets;                 ///< [J, 3] float32, local offsets (file units)
  std::vector<int64_t> rotation_slot;    ///< per joint: first slot of its 6D block, -1 = identity
  std::vector<int64_t> translation_slot; ///< per joint: first slot of its "translate" (replaces the offset), -1 = none

  /// Joints matched to the schema's controllers by name ("rotate" and "translate" attributes).
  static FkLayout from(const rig::Skeleton& skeleton, const rig::RigSchema& schema);
  int64_t joints() const { return static_cast<int64_t>(parents.size()); }
};

/// Global joint positions [..., J, 3] of unnormalised pose vectors [..., D] (torch ops, so
/// gradients flow into the pose).
torch::Tensor fk_positions(const torch::Tensor& pose, const FkLayout& layout);

/// The position loss of one batch: mean over the frames of `frame_mask` [B, N] (reduced as the
/// pose loss is, train::reduce_frames) of the sum over J*3 coordinates of |FK(pred) - FK(gt)| /
/// std. pred, gt [B, N, D] unnormalised; std [J*3].
torch::Tensor fk_position_l1(const torch::Tensor& pred, const torch::Tensor& gt, const FkLayout& layout,
                             const torch::Tensor& position_std, const torch::Tensor& frame_mask,
                             LossReduction reduction = LossReduction::kFrames);

/// Per-coordinate std [J*3] of the global positions of `poses` (a list of [N, D] unnormalised,
/// root-relative windows), floored at 1% of the largest so that no coordinate dominates.
torch::Tensor fk_position_std(const std::vector<torch::Tensor>& poses, const FkLayout& layout);

}  // namespace aislib::train

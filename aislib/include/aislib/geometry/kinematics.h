#pragma once
// Forward kinematics for a parent-index skeleton, batched over leading dims.

#include <torch/types.h>

#include <vector>

namespace aislib::geometry {

struct FkResult {
  torch::Tensor global_rotations;  ///< [..., J, 4] unit quaternions, w-first
  torch::Tensor global_positions;  ///< [..., J, 3]
};

/// local_rotations [..., J, 4] (quaternions) ; offsets [J, 3] or [..., J, 3] (local translation of
/// each joint relative to its parent, as BVH OFFSET; the root's offset is ignored and replaced by
/// root_positions) ; root_positions [..., 3]. parents[j] < j for every j > 0 and parents[0] == -1.
/// Leading dims of the three inputs broadcast. Local rotations are used as given (unit expected).
/// Throws std::invalid_argument on a malformed parent list or mismatched shapes.
FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& offsets,
                            const torch::Tensor& root_positions,
                            const std::vector<int64_t>& parents);

}  // namespace aislib::geometry

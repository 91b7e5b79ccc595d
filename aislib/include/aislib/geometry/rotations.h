#pragma once
// Batched rotation math on torch tensors. Every function accepts any leading dimensions ("...")
// and float32 or float64, and returns the same dtype and device as its input.
//
// Conventions (see docs/geometry.md):
//  - Quaternions are w-first (w, x, y, z) with the Hamilton product.
//  - Rotation matrices act on column vectors: v' = R v.
//  - Euler angles are radians, intrinsic, in BVH channel order: for order "ZYX" the angles
//    (a0, a1, a2) give R = Rz(a0) * Ry(a1) * Rx(a2).
//  - 6D (Zhou et al. 2019) keeps the first two COLUMNS of R: sixd = [R[:,0], R[:,1]] (6 values,
//    column 0 first). Back to R: x = normalise(a1), z = normalise(x × a2), y = z × x.
//  - Axis-angle is a 3-vector whose direction is the axis and whose norm is the angle.

#include <string>

#include <torch/types.h>

namespace aislib::geometry {

/// The six Euler orders, named by their channel order.
enum class EulerOrder { kXYZ, kXZY, kYXZ, kYZX, kZXY, kZYX };

/// Parses "XYZ" ... "ZYX" (case-insensitive); throws std::invalid_argument listing the orders.
EulerOrder parse_euler_order(const std::string& name);
std::string to_string(EulerOrder order);

// --- Quaternions: [..., 4] ---
torch::Tensor quat_normalize(const torch::Tensor& q);
torch::Tensor quat_conjugate(const torch::Tensor& q);
/// Hamilton product a ⊗ b; broadcasts leading dims.
torch::Tensor quat_multiply(const torch::Tensor& a, const torch::Tensor& b);
/// Rotates vectors v [..., 3] by unit quaternions q [..., 4].
torch::Tensor quat_rotate(const torch::Tensor& q, const torch::Tensor& v);
/// Makes q[t] and q[t-1] lie in the same hemisphere along dimension `time_dim` (sign continuity).
torch::Tensor quat_fix_sign_continuity(const torch::Tensor& q, int64_t time_dim = 0);
/// Shortest-path SLERP between unit quaternions; t broadcasts against [..., 1] (t is [...] or [..., 1]).
/// Stable for nearly identical (falls back to normalised lerp) and near-antipodal inputs.
torch::Tensor quat_slerp(const torch::Tensor& q0, const torch::Tensor& q1, const torch::Tensor& t);

// --- Conversions ---
torch::Tensor quat_to_matrix(const torch::Tensor& q);        ///< [...,4] -> [...,3,3]
torch::Tensor matrix_to_quat(const torch::Tensor& m);        ///< [...,3,3] -> [...,4], w >= 0
torch::Tensor euler_to_matrix(const torch::Tensor& angles, EulerOrder order);  ///< [...,3] -> [...,3,3]
torch::Tensor matrix_to_euler(const torch::Tensor& m, EulerOrder order);       ///< [...,3,3] -> [...,3]
torch::Tensor euler_to_quat(const torch::Tensor& angles, EulerOrder order);    ///< [...,3] -> [...,4]
torch::Tensor quat_to_euler(const torch::Tensor& q, EulerOrder order);         ///< [...,4] -> [...,3]
torch::Tensor matrix_to_sixd(const torch::Tensor& m);        ///< [...,3,3] -> [...,6]
/// Gram–Schmidt: always orthonormal with det +1, also for non-orthogonal input.
torch::Tensor sixd_to_matrix(const torch::Tensor& sixd);     ///< [...,6] -> [...,3,3]
torch::Tensor quat_to_sixd(const torch::Tensor& q);          ///< [...,4] -> [...,6]
torch::Tensor sixd_to_quat(const torch::Tensor& sixd);       ///< [...,6] -> [...,4]
torch::Tensor axis_angle_to_quat(const torch::Tensor& aa);   ///< [...,3] -> [...,4]
torch::Tensor quat_to_axis_angle(const torch::Tensor& q);    ///< [...,4] -> [...,3], angle in [0, pi]
torch::Tensor axis_angle_to_matrix(const torch::Tensor& aa); ///< [...,3] -> [...,3,3]
torch::Tensor matrix_to_axis_angle(const torch::Tensor& m);  ///< [...,3,3] -> [...,3]

}  // namespace aislib::geometry

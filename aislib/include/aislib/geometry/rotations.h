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
//
// Malformed shapes or non-float tensors throw std::invalid_argument naming the function.

#include <torch/types.h>

#include <string>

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
/// time_dim indexes q's dims (negative counts from the end) and must not be the last one; q[0] is
/// kept and every later frame is flipped or not so that dot(q[t], q[t-1]) >= 0.
torch::Tensor quat_fix_sign_continuity(const torch::Tensor& q, int64_t time_dim = 0);
/// Shortest-path SLERP between unit quaternions; t broadcasts against [..., 1]: t is taken as
/// [..., 1] when it has at least the quaternions' rank and a trailing 1, otherwise as [...].
/// Stable for nearly identical (falls back to normalised lerp) and near-antipodal inputs.
/// The result is normalised.
torch::Tensor quat_slerp(const torch::Tensor& q0, const torch::Tensor& q1, const torch::Tensor& t);

// --- Conversions ---
/// [...,4] -> [...,3,3]; q need not be unit (uses 2 / |q|^2).
torch::Tensor quat_to_matrix(const torch::Tensor& q);
/// [...,3,3] -> [...,4], unit, w >= 0 (Shepperd's method).
torch::Tensor matrix_to_quat(const torch::Tensor& m);
/// [...,3] -> [...,3,3]
torch::Tensor euler_to_matrix(const torch::Tensor& angles, EulerOrder order);
/// [...,3,3] -> [...,3]: a0, a2 in (-pi, pi], a1 in [-pi/2, pi/2]. At gimbal lock
/// (|cos a1| below 1e-12 in float64, 1e-6 in float32) a2 ~ 0 and a0 takes the whole remaining turn.
torch::Tensor matrix_to_euler(const torch::Tensor& m, EulerOrder order);
/// [...,3] -> [...,4]
torch::Tensor euler_to_quat(const torch::Tensor& angles, EulerOrder order);
/// [...,4] -> [...,3], as matrix_to_euler.
torch::Tensor quat_to_euler(const torch::Tensor& q, EulerOrder order);
/// [...,3,3] -> [...,6]
torch::Tensor matrix_to_sixd(const torch::Tensor& m);
/// [...,6] -> [...,3,3]. Gram–Schmidt: always orthonormal with det +1, also for non-orthogonal
/// input (a2 parallel to a1 is degenerate).
torch::Tensor sixd_to_matrix(const torch::Tensor& sixd);
/// [...,4] -> [...,6]
torch::Tensor quat_to_sixd(const torch::Tensor& q);
/// [...,6] -> [...,4]
torch::Tensor sixd_to_quat(const torch::Tensor& sixd);
/// [...,3] -> [...,4]
torch::Tensor axis_angle_to_quat(const torch::Tensor& aa);
/// [...,4] -> [...,3], angle in [0, pi]
torch::Tensor quat_to_axis_angle(const torch::Tensor& q);
/// [...,3] -> [...,3,3]
torch::Tensor axis_angle_to_matrix(const torch::Tensor& aa);
/// [...,3,3] -> [...,3], angle in [0, pi]
torch::Tensor matrix_to_axis_angle(const torch::Tensor& m);

}  // namespace aislib::geometry

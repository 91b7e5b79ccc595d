#include "aislib/geometry/rotations.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace aislib::geometry {

using torch::Tensor;

namespace {

constexpr double kNormEps = 1e-12;

// Throws if `t` is not a floating tensor whose last dimension has size n (and, when min_dim > 1,
// that has at least min_dim dimensions).
void check_shape(const Tensor& t, int64_t n, const char* fn, const char* arg, int64_t min_dim = 1) {
  if (!t.defined()) throw std::invalid_argument(std::string(fn) + ": " + arg + " is undefined");
  if (!t.is_floating_point()) {
    std::ostringstream os;
    os << fn << ": " << arg << " must be float32 or float64, got " << t.scalar_type();
    throw std::invalid_argument(os.str());
  }
  if (t.dim() < min_dim || t.size(-1) != n) {
    std::ostringstream os;
    os << fn << ": " << arg << " must have shape [..., " << n << "], got " << t.sizes();
    throw std::invalid_argument(os.str());
  }
}

void check_matrix(const Tensor& m, const char* fn) {
  check_shape(m, 3, fn, "m", 2);
  if (m.size(-2) != 3) {
    std::ostringstream os;
    os << fn << ": m must have shape [..., 3, 3], got " << m.sizes();
    throw std::invalid_argument(os.str());
  }
}

// m[..., r, c]
Tensor at(const Tensor& m, int64_t r, int64_t c) { return m.select(-2, r).select(-1, c); }

// Stacks 9 tensors of shape [...] (row-major) into [..., 3, 3].
Tensor stack_matrix(const std::vector<Tensor>& e) {
  auto sizes = e[0].sizes().vec();
  sizes.push_back(3);
  sizes.push_back(3);
  return torch::stack(e, -1).view(sizes);
}

Tensor cross3(const Tensor& a, const Tensor& b) {
  auto ax = a.select(-1, 0), ay = a.select(-1, 1), az = a.select(-1, 2);
  auto bx = b.select(-1, 0), by = b.select(-1, 1), bz = b.select(-1, 2);
  return torch::stack({ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx}, -1);
}

Tensor normalize_last(const Tensor& v) {
  return v / v.norm(2, {-1}, /*keepdim=*/true).clamp_min(kNormEps);
}

// Axis indices (0 = X, 1 = Y, 2 = Z) of an order, in channel order.
std::array<int, 3> axes_of(EulerOrder order) {
  switch (order) {
    case EulerOrder::kXYZ:
      return {0, 1, 2};
    case EulerOrder::kXZY:
      return {0, 2, 1};
    case EulerOrder::kYXZ:
      return {1, 0, 2};
    case EulerOrder::kYZX:
      return {1, 2, 0};
    case EulerOrder::kZXY:
      return {2, 0, 1};
    case EulerOrder::kZYX:
      return {2, 1, 0};
  }
  throw std::invalid_argument("unknown EulerOrder value");
}

// Rotation about a principal axis by `angle` [...] -> [..., 3, 3].
Tensor elementary_matrix(int axis, const Tensor& angle) {
  auto c = angle.cos(), s = angle.sin();
  auto o = torch::ones_like(angle), z = torch::zeros_like(angle);
  switch (axis) {
    case 0:
      return stack_matrix({o, z, z, z, c, -s, z, s, c});
    case 1:
      return stack_matrix({c, z, s, z, o, z, -s, z, c});
    default:
      return stack_matrix({c, -s, z, s, c, z, z, z, o});
  }
}

// Rotation about a principal axis by `angle` [...] -> [..., 4].
Tensor elementary_quat(int axis, const Tensor& angle) {
  auto half = angle * 0.5;
  auto z = torch::zeros_like(angle);
  std::vector<Tensor> e = {half.cos(), z, z, z};
  e[1 + axis] = half.sin();
  return torch::stack(e, -1);
}

}  // namespace

EulerOrder parse_euler_order(const std::string& name) {
  std::string up = name;
  std::transform(up.begin(), up.end(), up.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  for (auto o : {EulerOrder::kXYZ, EulerOrder::kXZY, EulerOrder::kYXZ, EulerOrder::kYZX,
                 EulerOrder::kZXY, EulerOrder::kZYX}) {
    if (to_string(o) == up) return o;
  }
  throw std::invalid_argument("unknown Euler order '" + name +
                              "' (known: XYZ, XZY, YXZ, YZX, ZXY, ZYX)");
}

std::string to_string(EulerOrder order) {
  const char names[] = "XYZ";
  auto a = axes_of(order);
  return {names[a[0]], names[a[1]], names[a[2]]};
}

// --- Quaternions ---

Tensor quat_normalize(const Tensor& q) {
  check_shape(q, 4, "quat_normalize", "q");
  return normalize_last(q);
}

Tensor quat_conjugate(const Tensor& q) {
  check_shape(q, 4, "quat_conjugate", "q");
  return torch::cat({q.narrow(-1, 0, 1), -q.narrow(-1, 1, 3)}, -1);
}

Tensor quat_multiply(const Tensor& a, const Tensor& b) {
  check_shape(a, 4, "quat_multiply", "a");
  check_shape(b, 4, "quat_multiply", "b");
  auto aw = a.select(-1, 0), ax = a.select(-1, 1), ay = a.select(-1, 2), az = a.select(-1, 3);
  auto bw = b.select(-1, 0), bx = b.select(-1, 1), by = b.select(-1, 2), bz = b.select(-1, 3);
  return torch::stack({aw * bw - ax * bx - ay * by - az * bz,  //
                       aw * bx + ax * bw + ay * bz - az * by,  //
                       aw * by - ax * bz + ay * bw + az * bx,  //
                       aw * bz + ax * by - ay * bx + az * bw},
                      -1);
}

Tensor quat_rotate(const Tensor& q, const Tensor& v) {
  check_shape(q, 4, "quat_rotate", "q");
  check_shape(v, 3, "quat_rotate", "v");
  // v' = v + w t + u × t with t = 2 u × v (expanded q v q*, for unit q).
  auto w = q.narrow(-1, 0, 1), u = q.narrow(-1, 1, 3);
  auto t = 2.0 * cross3(u, v);
  return v + w * t + cross3(u, t);
}

Tensor quat_fix_sign_continuity(const Tensor& q, int64_t time_dim) {
  check_shape(q, 4, "quat_fix_sign_continuity", "q", 2);
  const int64_t nd = q.dim();
  const int64_t d = time_dim < 0 ? time_dim + nd : time_dim;
  if (d < 0 || d >= nd - 1) {
    std::ostringstream os;
    os << "quat_fix_sign_continuity: time_dim " << time_dim << " is not a leading dim of "
       << q.sizes();
    throw std::invalid_argument(os.str());
  }
  const int64_t T = q.size(d);
  if (T < 2) return q.clone();
  // s[t] = s[t-1] * sign(q[t]·q[t-1]) so that every flipped pair has a non-negative dot.
  auto dots = (q.narrow(d, 1, T - 1) * q.narrow(d, 0, T - 1)).sum(-1, /*keepdim=*/true);
  auto step = torch::where(dots < 0, -torch::ones_like(dots), torch::ones_like(dots));
  auto first = torch::ones_like(step.narrow(d, 0, 1));
  auto sign = torch::cat({first, step}, d).cumprod(d);
  return q * sign;
}

Tensor quat_slerp(const Tensor& q0, const Tensor& q1, const Tensor& t) {
  check_shape(q0, 4, "quat_slerp", "q0");
  check_shape(q1, 4, "quat_slerp", "q1");
  if (!t.defined()) throw std::invalid_argument("quat_slerp: t is undefined");
  // t is [..., 1] when it already has the quaternions' rank and a trailing 1; otherwise [...].
  const bool trailing_one =
      t.dim() > 0 && t.dim() >= std::max(q0.dim(), q1.dim()) && t.size(-1) == 1;
  auto tt = (trailing_one ? t : t.unsqueeze(-1)).to(q0.options());

  // Shortest path: put q1 in q0's hemisphere.
  auto dot = (q0 * q1).sum(-1, /*keepdim=*/true);
  auto q1s = torch::where(dot < 0, -q1, q1);
  // Angle on the 4-sphere from the chord lengths: accurate near 0 and near pi/2, unlike acos(dot).
  auto theta = 2.0 * torch::atan2((q0 - q1s).norm(2, {-1}, true), (q0 + q1s).norm(2, {-1}, true));
  // Below this angle, normalised lerp equals SLERP to far below float64 rounding and avoids 0/0.
  auto nearly_equal = theta < 1e-4;
  auto sin_theta = torch::where(nearly_equal, torch::ones_like(theta), theta.sin());
  auto w0 = torch::where(nearly_equal, 1.0 - tt, ((1.0 - tt) * theta).sin() / sin_theta);
  auto w1 = torch::where(nearly_equal, tt, (tt * theta).sin() / sin_theta);
  return normalize_last(w0 * q0 + w1 * q1s);
}

// --- Conversions ---

Tensor quat_to_matrix(const Tensor& q) {
  check_shape(q, 4, "quat_to_matrix", "q");
  auto w = q.select(-1, 0), x = q.select(-1, 1), y = q.select(-1, 2), z = q.select(-1, 3);
  // 2 / |q|^2 makes the result a rotation for any non-zero q.
  auto s = 2.0 / (q * q).sum(-1).clamp_min(kNormEps);
  auto xx = s * x * x, yy = s * y * y, zz = s * z * z;
  auto xy = s * x * y, xz = s * x * z, yz = s * y * z;
  auto wx = s * w * x, wy = s * w * y, wz = s * w * z;
  return stack_matrix({1.0 - (yy + zz), xy - wz, xz + wy,  //
                       xy + wz, 1.0 - (xx + zz), yz - wx,  //
                       xz - wy, yz + wx, 1.0 - (xx + yy)});
}

Tensor matrix_to_quat(const Tensor& m) {
  check_matrix(m, "matrix_to_quat");
  auto m00 = at(m, 0, 0), m01 = at(m, 0, 1), m02 = at(m, 0, 2);
  auto m10 = at(m, 1, 0), m11 = at(m, 1, 1), m12 = at(m, 1, 2);
  auto m20 = at(m, 2, 0), m21 = at(m, 2, 1), m22 = at(m, 2, 2);
  // Shepperd: 4w², 4x², 4y², 4z²; divide by the largest, which is >= 1 for a rotation.
  auto t_w = 1.0 + m00 + m11 + m22;
  auto t_x = 1.0 + m00 - m11 - m22;
  auto t_y = 1.0 - m00 + m11 - m22;
  auto t_z = 1.0 - m00 - m11 + m22;
  auto diag = torch::stack({t_w, t_x, t_y, t_z}, -1);  // [..., 4]
  // Candidate i is (its row) / (2 sqrt(t_i)); the clamp only guards the rows that are not chosen.
  auto rows = torch::stack({torch::stack({t_w, m21 - m12, m02 - m20, m10 - m01}, -1),
                            torch::stack({m21 - m12, t_x, m01 + m10, m02 + m20}, -1),
                            torch::stack({m02 - m20, m01 + m10, t_y, m12 + m21}, -1),
                            torch::stack({m10 - m01, m02 + m20, m12 + m21, t_z}, -1)},
                           -2);  // [..., 4, 4]
  auto denom = 2.0 * diag.clamp_min(0.01).sqrt();
  auto candidates = rows / denom.unsqueeze(-1);
  auto best = diag.argmax(-1, /*keepdim=*/true);  // [..., 1]
  auto index_sizes = candidates.sizes().vec();
  index_sizes[index_sizes.size() - 2] = 1;
  auto q = candidates.gather(-2, best.unsqueeze(-1).expand(index_sizes)).squeeze(-2);
  q = torch::where(q.narrow(-1, 0, 1) < 0, -q, q);
  return normalize_last(q);
}

Tensor euler_to_matrix(const Tensor& angles, EulerOrder order) {
  check_shape(angles, 3, "euler_to_matrix", "angles");
  auto ax = axes_of(order);
  return torch::matmul(torch::matmul(elementary_matrix(ax[0], angles.select(-1, 0)),
                                     elementary_matrix(ax[1], angles.select(-1, 1))),
                       elementary_matrix(ax[2], angles.select(-1, 2)));
}

Tensor matrix_to_euler(const Tensor& m, EulerOrder order) {
  check_matrix(m, "matrix_to_euler");
  auto ax = axes_of(order);
  const int i = ax[0], j = ax[1], k = ax[2];
  // R = R_i(a) R_j(b) R_k(c). s = +1 for cyclic orders (XYZ, YZX, ZXY), -1 otherwise; then
  // R[i][k] = s sin b, (R[i][i], R[i][j]) = cos b (cos c, -s sin c),
  // (R[k][k], R[j][k]) = cos b (cos a, -s sin a).
  const double s = (j == (i + 1) % 3) ? 1.0 : -1.0;
  // cos b = hypot(R[i][i], R[i][j]), written so that its gradient is 0, not NaN, at exactly 0.
  auto sq = at(m, i, i).square() + at(m, i, j).square();
  auto exact_zero = sq == 0;
  auto cos_b = torch::where(exact_zero, torch::zeros_like(sq),
                            torch::where(exact_zero, torch::ones_like(sq), sq).sqrt());
  auto b = torch::atan2(s * at(m, i, k), cos_b);
  // Gimbal lock (cos b ~ 0): only a ± c is defined; take c = 0, i.e. a from column j of R_i(a).
  const double lock_eps = m.scalar_type() == torch::kFloat64 ? 1e-12 : 1e-6;
  auto lock = cos_b < lock_eps;
  // a_free's arguments are ~0 at the lock: feed it (0, 1) there so its gradient stays finite.
  auto a_free = torch::atan2(torch::where(lock, torch::zeros_like(cos_b), -s * at(m, j, k)),
                             torch::where(lock, torch::ones_like(cos_b), at(m, k, k)));
  auto a_lock = torch::atan2(s * at(m, k, j), at(m, j, j));
  auto a = torch::where(lock, a_lock, a_free);
  // c from the residual R_k(c) = (R_i(a) R_j(b))^T R. Any error in a only leaks into the matrix
  // as cos(b) * error, so this stays exact near gimbal lock, where a itself is ill-conditioned.
  auto ab = torch::matmul(elementary_matrix(i, a), elementary_matrix(j, b));
  auto rk = torch::matmul(ab.transpose(-1, -2), m);
  const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  auto c = torch::atan2(at(rk, k2, k1) - at(rk, k1, k2), at(rk, k1, k1) + at(rk, k2, k2));
  return torch::stack({a, b, c}, -1);
}

Tensor euler_to_quat(const Tensor& angles, EulerOrder order) {
  check_shape(angles, 3, "euler_to_quat", "angles");
  auto ax = axes_of(order);
  return quat_multiply(elementary_quat(ax[0], angles.select(-1, 0)),
                       quat_multiply(elementary_quat(ax[1], angles.select(-1, 1)),
                                     elementary_quat(ax[2], angles.select(-1, 2))));
}

Tensor quat_to_euler(const Tensor& q, EulerOrder order) {
  check_shape(q, 4, "quat_to_euler", "q");
  return matrix_to_euler(quat_to_matrix(q), order);
}

Tensor matrix_to_sixd(const Tensor& m) {
  check_matrix(m, "matrix_to_sixd");
  return torch::cat({m.select(-1, 0), m.select(-1, 1)}, -1);
}

Tensor sixd_to_matrix(const Tensor& sixd) {
  check_shape(sixd, 6, "sixd_to_matrix", "sixd");
  auto x = normalize_last(sixd.narrow(-1, 0, 3));
  auto z = normalize_last(cross3(x, sixd.narrow(-1, 3, 3)));
  auto y = cross3(z, x);
  return torch::stack({x, y, z}, -1);  // columns
}

Tensor quat_to_sixd(const Tensor& q) {
  check_shape(q, 4, "quat_to_sixd", "q");
  return matrix_to_sixd(quat_to_matrix(q));
}

Tensor sixd_to_quat(const Tensor& sixd) {
  check_shape(sixd, 6, "sixd_to_quat", "sixd");
  return matrix_to_quat(sixd_to_matrix(sixd));
}

Tensor axis_angle_to_quat(const Tensor& aa) {
  check_shape(aa, 3, "axis_angle_to_quat", "aa");
  auto angle = aa.norm(2, {-1}, /*keepdim=*/true);
  auto half = 0.5 * angle;
  // sin(angle/2) / angle, with its Taylor series where the division would be 0/0.
  auto small = angle < 1e-4;
  auto safe = torch::where(small, torch::ones_like(angle), angle);
  auto k = torch::where(small, 0.5 - angle * angle / 48.0, half.sin() / safe);
  return torch::cat({half.cos(), aa * k}, -1);
}

Tensor quat_to_axis_angle(const Tensor& q) {
  check_shape(q, 4, "quat_to_axis_angle", "q");
  auto qn = normalize_last(q);
  qn = torch::where(qn.narrow(-1, 0, 1) < 0, -qn, qn);  // angle in [0, pi]
  auto w = qn.narrow(-1, 0, 1), v = qn.narrow(-1, 1, 3);
  auto s = v.norm(2, {-1}, /*keepdim=*/true);
  auto angle = 2.0 * torch::atan2(s, w);
  // angle / s, with its Taylor series in u = s / w (w ~ 1 there) where the division would be 0/0.
  auto small = s < 1e-4;
  auto safe_s = torch::where(small, torch::ones_like(s), s);
  auto safe_w = torch::where(small, w, torch::ones_like(w));
  auto u2 = (s / safe_w).square();
  auto k = torch::where(small, 2.0 / safe_w * (1.0 - u2 / 3.0), angle / safe_s);
  return v * k;
}

Tensor axis_angle_to_matrix(const Tensor& aa) {
  check_shape(aa, 3, "axis_angle_to_matrix", "aa");
  return quat_to_matrix(axis_angle_to_quat(aa));
}

Tensor matrix_to_axis_angle(const Tensor& m) {
  check_matrix(m, "matrix_to_axis_angle");
  return quat_to_axis_angle(matrix_to_quat(m));
}

}  // namespace aislib::geometry

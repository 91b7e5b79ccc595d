#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

// Torch pulls in glog, whose CHECK macro would silently replace Catch's: include Catch last.
// clang-format off
#include <torch/types.h>
#include "aislib/geometry/kinematics.h"
#include "aislib/geometry/rotations.h"
#include <catch2/catch.hpp>
// clang-format on

using namespace aislib::geometry;
using torch::Tensor;

namespace {

constexpr double kPi = 3.14159265358979323846;

double tol_for(torch::Dtype dtype) { return dtype == torch::kFloat64 ? 1e-10 : 1e-5; }

double max_err(const Tensor& a, const Tensor& b) {
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

// q and -q are the same rotation.
double quat_err(const Tensor& a, const Tensor& b) {
  auto a64 = a.to(torch::kFloat64), b64 = b.to(torch::kFloat64);
  return torch::minimum((a64 - b64).abs().amax(-1), (a64 + b64).abs().amax(-1))
      .max()
      .item<double>();
}

Tensor t64(std::vector<double> v) { return torch::tensor(v, torch::kFloat64); }

// --- Independent double-precision helpers (no library code) ---
using Quat = std::array<double, 4>;
using Mat3 = std::array<std::array<double, 3>, 3>;

Quat axis_angle_quat(double x, double y, double z, double angle) {
  const double n = std::sqrt(x * x + y * y + z * z);
  const double s = std::sin(angle / 2) / n;
  return {std::cos(angle / 2), x * s, y * s, z * s};
}

Quat hamilton(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

Mat3 elementary(int axis, double t) {
  const double c = std::cos(t), s = std::sin(t);
  if (axis == 0) return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
  if (axis == 1) return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
  return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
}

Mat3 matmul3(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[i][j] += a[i][k] * b[k][j];
  return r;
}

struct OrderCase {
  EulerOrder order;
  const char* name;
  std::array<int, 3> axes;
};
const std::vector<OrderCase> kOrders = {
    {EulerOrder::kXYZ, "XYZ", {0, 1, 2}}, {EulerOrder::kXZY, "XZY", {0, 2, 1}},
    {EulerOrder::kYXZ, "YXZ", {1, 0, 2}}, {EulerOrder::kYZX, "YZX", {1, 2, 0}},
    {EulerOrder::kZXY, "ZXY", {2, 0, 1}}, {EulerOrder::kZYX, "ZYX", {2, 1, 0}}};

// Reference rotation matrix by Rodrigues' formula from the quaternion's axis and angle.
Tensor rodrigues_from_quat(const Tensor& q64) {
  auto w = q64.select(-1, 0), v = q64.narrow(-1, 1, 3);
  auto s = v.norm(2, {-1});
  auto theta = 2.0 * torch::atan2(s, w);
  auto axis = torch::where((s > 0).unsqueeze(-1), v / s.clamp_min(1e-300).unsqueeze(-1),
                           t64({1, 0, 0}).expand_as(v));
  auto x = axis.select(-1, 0), y = axis.select(-1, 1), z = axis.select(-1, 2);
  auto zero = torch::zeros_like(x);
  auto K = torch::stack({zero, -z, y, z, zero, -x, -y, x, zero}, -1).view({-1, 3, 3});
  auto eye = torch::eye(3, torch::kFloat64).expand_as(K);
  auto st = theta.sin().view({-1, 1, 1}), ct = theta.cos().view({-1, 1, 1});
  return eye + st * K + (1.0 - ct) * torch::matmul(K, K);
}

// 10,000 rotations: uniform random ones plus the cases that break naive formulas.
Tensor sample_quats() {
  torch::manual_seed(1234);
  auto q = torch::randn({10000, 4}, torch::kFloat64);
  std::vector<Quat> special = {
      {1, 0, 0, 0},
      {0, 1, 0, 0},  // pi about each axis: trace = -1, Shepperd picks x, y, z
      {0, 0, 1, 0},
      {0, 0, 0, 1},
      {-0.5, 0.5, 0.5, 0.5},  // negative w
      axis_angle_quat(1, 2, 3, kPi),
      axis_angle_quat(-1, 0.5, 0.2, kPi - 1e-7),
      axis_angle_quat(0.3, -0.4, 1, kPi - 1e-4),
      axis_angle_quat(0.3, -0.4, 1, 1e-8),
      axis_angle_quat(1, 1, 1, 1e-3),
      axis_angle_quat(0, 0, 1, kPi / 2),
      axis_angle_quat(0, 1, 0, -kPi / 2),
  };
  // Gimbal-locked rotations of every order (middle angle +-pi/2, and just off it).
  for (const auto& oc : kOrders) {
    for (double b : {kPi / 2, -kPi / 2, kPi / 2 - 1e-6, -kPi / 2 + 1e-9}) {
      Quat qa = axis_angle_quat(oc.axes[0] == 0, oc.axes[0] == 1, oc.axes[0] == 2, 0.4);
      Quat qb = axis_angle_quat(oc.axes[1] == 0, oc.axes[1] == 1, oc.axes[1] == 2, b);
      Quat qc = axis_angle_quat(oc.axes[2] == 0, oc.axes[2] == 1, oc.axes[2] == 2, -1.1);
      special.push_back(hamilton(qa, hamilton(qb, qc)));
    }
  }
  for (size_t i = 0; i < special.size(); ++i) {
    q[static_cast<int64_t>(i)] = t64({special[i][0], special[i][1], special[i][2], special[i][3]});
  }
  return q / q.norm(2, {-1}, true);
}

enum class Kind { kQuat, kMatrix, kSixd, kAxisAngle, kEuler };
struct Rep {
  Kind kind;
  EulerOrder order;
  std::string name;
};

std::vector<Rep> all_reps() {
  std::vector<Rep> reps = {{Kind::kQuat, EulerOrder::kXYZ, "quat"},
                           {Kind::kMatrix, EulerOrder::kXYZ, "matrix"},
                           {Kind::kSixd, EulerOrder::kXYZ, "6D"},
                           {Kind::kAxisAngle, EulerOrder::kXYZ, "axis-angle"}};
  for (const auto& oc : kOrders)
    reps.push_back({Kind::kEuler, oc.order, std::string("euler ") + oc.name});
  return reps;
}

Tensor from_quat(const Rep& r, const Tensor& q) {
  switch (r.kind) {
    case Kind::kQuat:
      return q;
    case Kind::kMatrix:
      return quat_to_matrix(q);
    case Kind::kSixd:
      return quat_to_sixd(q);
    case Kind::kAxisAngle:
      return quat_to_axis_angle(q);
    case Kind::kEuler:
      return quat_to_euler(q, r.order);
  }
  return {};
}
Tensor to_quat(const Rep& r, const Tensor& x) {
  switch (r.kind) {
    case Kind::kQuat:
      return x;
    case Kind::kMatrix:
      return matrix_to_quat(x);
    case Kind::kSixd:
      return sixd_to_quat(x);
    case Kind::kAxisAngle:
      return axis_angle_to_quat(x);
    case Kind::kEuler:
      return euler_to_quat(x, r.order);
  }
  return {};
}
Tensor from_matrix(const Rep& r, const Tensor& m) {
  switch (r.kind) {
    case Kind::kQuat:
      return matrix_to_quat(m);
    case Kind::kMatrix:
      return m;
    case Kind::kSixd:
      return matrix_to_sixd(m);
    case Kind::kAxisAngle:
      return matrix_to_axis_angle(m);
    case Kind::kEuler:
      return matrix_to_euler(m, r.order);
  }
  return {};
}
Tensor to_matrix(const Rep& r, const Tensor& x) {
  switch (r.kind) {
    case Kind::kQuat:
      return quat_to_matrix(x);
    case Kind::kMatrix:
      return x;
    case Kind::kSixd:
      return sixd_to_matrix(x);
    case Kind::kAxisAngle:
      return axis_angle_to_matrix(x);
    case Kind::kEuler:
      return euler_to_matrix(x, r.order);
  }
  return {};
}
// Uses the direct function where the API has one, else goes through the matrix.
Tensor convert(const Rep& a, const Rep& b, const Tensor& x) {
  if (a.kind == Kind::kQuat) return from_quat(b, x);
  if (b.kind == Kind::kQuat) return to_quat(a, x);
  if (a.kind == Kind::kMatrix) return from_matrix(b, x);
  if (b.kind == Kind::kMatrix) return to_matrix(a, x);
  return from_matrix(b, to_matrix(a, x));
}
// Quaternions compare sign-invariantly; axis-angle (at pi) and Euler (at gimbal lock) are not
// unique, so they compare as matrices.
double rep_err(const Rep& r, const Tensor& x, const Tensor& y) {
  switch (r.kind) {
    case Kind::kQuat:
      return quat_err(x, y);
    case Kind::kMatrix:
    case Kind::kSixd:
      return max_err(x, y);
    default:
      return max_err(to_matrix(r, x), to_matrix(r, y));
  }
}

}  // namespace

TEST_CASE("every pair of representations round-trips 10,000 rotations", "[geometry]") {
  const auto q64 = sample_quats();
  const auto reps = all_reps();
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const double tol = tol_for(dtype);
    const auto q = q64.to(dtype);
    const auto r_ref = rodrigues_from_quat(q.to(torch::kFloat64));  // of the rounded inputs
    for (const auto& a : reps) {
      const auto xa = from_quat(a, q);
      INFO("dtype " << dtype << ", " << a.name);
      CHECK(xa.scalar_type() == dtype);
      CHECK(max_err(to_matrix(a, xa), r_ref) < tol);
      for (const auto& b : reps) {
        if (&a == &b) continue;
        INFO(a.name << " -> " << b.name << " -> " << a.name);
        const auto xb = convert(a, b, xa);
        CHECK(xb.scalar_type() == dtype);
        CHECK(max_err(to_matrix(b, xb), r_ref) < tol);
        CHECK(rep_err(a, convert(b, a, xb), xa) < tol);
      }
    }
  }
}

TEST_CASE("matrix_to_quat returns w >= 0 unit quaternions, also for non-orthogonal input",
          "[geometry]") {
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    auto q = sample_quats().to(dtype);
    auto back = matrix_to_quat(quat_to_matrix(q));
    CHECK(back.select(-1, 0).min().item<double>() >= 0);
    CHECK(max_err(back.norm(2, {-1}), torch::ones({q.size(0)})) < tol_for(dtype));
    auto noisy = quat_to_matrix(q) + 1e-3 * torch::randn({q.size(0), 3, 3}, dtype);
    auto qn = matrix_to_quat(noisy);
    CHECK(torch::isfinite(qn).all().item<bool>());
    CHECK(max_err(qn.norm(2, {-1}), torch::ones({q.size(0)})) < tol_for(dtype));
    CHECK(quat_err(qn, q) < 5e-3);
  }
}

TEST_CASE("Euler angles are recovered exactly away from gimbal lock", "[geometry]") {
  torch::manual_seed(5);
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    auto u = torch::rand({10000, 3}, torch::kFloat64) * 2.0 - 1.0;
    // a, c in (-pi, pi); b in (-pi/2, pi/2) kept 0.05 rad away from the lock.
    auto angles = torch::stack({u.select(1, 0) * (kPi - 1e-3), u.select(1, 1) * (kPi / 2 - 0.05),
                                u.select(1, 2) * (kPi - 1e-3)},
                               1)
                      .to(dtype);
    for (const auto& oc : kOrders) {
      INFO(oc.name << " " << dtype);
      // Angle error is the matrix error amplified by at most 1/cos(b) ~ 20 here.
      CHECK(max_err(matrix_to_euler(euler_to_matrix(angles, oc.order), oc.order), angles) <
            20 * tol_for(dtype));
      CHECK(max_err(quat_to_euler(euler_to_quat(angles, oc.order), oc.order), angles) <
            20 * tol_for(dtype));
    }
  }
}

TEST_CASE("Euler round trips at and near gimbal lock are finite and exact as matrices",
          "[geometry]") {
  std::vector<double> deltas = {0, 1e-12, -1e-10, 1e-8, -1e-7, 1e-6, -3e-6, 1e-5, -1e-4, 1e-3};
  std::vector<std::array<double, 3>> rows;
  for (double sign : {1.0, -1.0})
    for (double d : deltas)
      for (double a : {-2.5, 0.3, 3.0})
        for (double c : {-1.0, 0.7, 2.9}) rows.push_back({a, sign * kPi / 2 + d, c});
  auto angles64 = torch::empty({static_cast<int64_t>(rows.size()), 3}, torch::kFloat64);
  for (size_t r = 0; r < rows.size(); ++r)
    angles64[static_cast<int64_t>(r)] = t64({rows[r][0], rows[r][1], rows[r][2]});

  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    auto angles = angles64.to(dtype);
    for (const auto& oc : kOrders) {
      INFO(oc.name << " " << dtype);
      auto m = euler_to_matrix(angles, oc.order);
      auto e = matrix_to_euler(m, oc.order);
      CHECK(torch::isfinite(e).all().item<bool>());
      CHECK(max_err(euler_to_matrix(e, oc.order), m) < tol_for(dtype));
      auto eq = quat_to_euler(euler_to_quat(angles, oc.order), oc.order);
      CHECK(torch::isfinite(eq).all().item<bool>());
      CHECK(max_err(euler_to_matrix(eq, oc.order), m) < tol_for(dtype));
    }
  }
  // Exactly locked: the convention puts everything in the first angle (c = 0).
  for (const auto& oc : kOrders) {
    auto locked = t64({0.3, kPi / 2, 0.7}).view({1, 3});
    auto e = matrix_to_euler(euler_to_matrix(locked, oc.order), oc.order);
    INFO(oc.name);
    CHECK(std::abs(e[0][2].item<double>()) < 1e-9);
    CHECK(std::abs(e[0][1].item<double>() - kPi / 2) < 1e-9);
  }
}

TEST_CASE("euler_to_matrix equals the hand-built product of elementary rotations", "[geometry]") {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> uni(-kPi, kPi);
  const int n = 50;
  auto angles = torch::empty({n, 3}, torch::kFloat64);
  std::vector<std::array<double, 3>> raw(n);
  for (int r = 0; r < n; ++r) {
    raw[r] = {uni(rng), uni(rng) / 2, uni(rng)};
    angles[r] = t64({raw[r][0], raw[r][1], raw[r][2]});
  }
  for (const auto& oc : kOrders) {
    INFO(oc.name);
    CHECK(to_string(oc.order) == oc.name);
    CHECK(parse_euler_order(oc.name) == oc.order);
    auto expected = torch::empty({n, 3, 3}, torch::kFloat64);
    for (int r = 0; r < n; ++r) {
      // Intrinsic, channel order: R = R_first(a0) R_second(a1) R_third(a2).
      Mat3 m =
          matmul3(matmul3(elementary(oc.axes[0], raw[r][0]), elementary(oc.axes[1], raw[r][1])),
                  elementary(oc.axes[2], raw[r][2]));
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) expected[r][i][j] = m[i][j];
    }
    CHECK(max_err(euler_to_matrix(angles, oc.order), expected) < 1e-14);
    CHECK(max_err(quat_to_matrix(euler_to_quat(angles, oc.order)), expected) < 1e-14);
    CHECK(max_err(euler_to_matrix(angles.to(torch::kFloat32), oc.order), expected) < 1e-6);
  }
  // ZYX with (90°, 0, 0) is a pure z rotation: x -> y.
  auto rz = euler_to_matrix(t64({kPi / 2, 0, 0}), EulerOrder::kZYX);
  CHECK(max_err(torch::matmul(rz, t64({1, 0, 0})), t64({0, 1, 0})) < 1e-15);
  CHECK(parse_euler_order("zxy") == EulerOrder::kZXY);
  CHECK_THROWS_WITH(
      parse_euler_order("XYX"),
      Catch::Contains("unknown Euler order 'XYX' (known: XYZ, XZY, YXZ, YZX, ZXY, ZYX)"));
}

TEST_CASE("quaternion algebra matches matrices", "[geometry]") {
  torch::manual_seed(11);
  auto a = quat_normalize(torch::randn({1000, 4}, torch::kFloat64));
  auto b = quat_normalize(torch::randn({1000, 4}, torch::kFloat64));
  auto v = torch::randn({1000, 3}, torch::kFloat64);
  CHECK(max_err(a.norm(2, {-1}), torch::ones({1000})) < 1e-15);

  // Hamilton product by hand: i j = k, j i = -k, and the double-precision reference.
  auto i = t64({0, 1, 0, 0}), j = t64({0, 0, 1, 0});
  CHECK(max_err(quat_multiply(i, j), t64({0, 0, 0, 1})) == 0);
  CHECK(max_err(quat_multiply(j, i), t64({0, 0, 0, -1})) == 0);
  Quat qa = {0.1, -0.7, 0.3, 0.2}, qb = {-0.5, 0.4, 0.9, -0.6};
  Quat qab = hamilton(qa, qb);
  CHECK(max_err(quat_multiply(t64({qa[0], qa[1], qa[2], qa[3]}), t64({qb[0], qb[1], qb[2], qb[3]})),
                t64({qab[0], qab[1], qab[2], qab[3]})) < 1e-15);

  CHECK(max_err(quat_to_matrix(quat_multiply(a, b)),
                torch::matmul(quat_to_matrix(a), quat_to_matrix(b))) < 1e-14);
  CHECK(max_err(quat_rotate(a, v), torch::matmul(quat_to_matrix(a), v.unsqueeze(-1)).squeeze(-1)) <
        1e-14);
  CHECK(max_err(quat_multiply(a, quat_conjugate(a)), t64({1, 0, 0, 0}).expand({1000, 4})) < 1e-15);
  CHECK(max_err(quat_conjugate(t64({0.1, 0.2, 0.3, 0.4})), t64({0.1, -0.2, -0.3, -0.4})) == 0);
  // 90° about z takes x to y.
  auto qz = t64({std::sqrt(0.5), 0, 0, std::sqrt(0.5)});
  CHECK(max_err(quat_rotate(qz, t64({1, 0, 0})), t64({0, 1, 0})) < 1e-15);

  // Broadcasting: [2,1,4] x [3,4] -> [2,3,4].
  auto ab = quat_multiply(a.narrow(0, 0, 2).view({2, 1, 4}), b.narrow(0, 0, 3));
  REQUIRE(ab.sizes() == torch::IntArrayRef({2, 3, 4}));
  CHECK(max_err(ab[1][2], quat_multiply(a[1], b[2])) == 0);
  // float32 in, float32 out.
  auto a32 = a.to(torch::kFloat32);
  CHECK(quat_multiply(a32, a32).scalar_type() == torch::kFloat32);
  CHECK(max_err(quat_rotate(a32, v.to(torch::kFloat32)), quat_rotate(a, v)) < 1e-5);
  CHECK_THROWS_WITH(quat_multiply(t64({1, 0, 0}), a),
                    Catch::Contains("must have shape [..., 4], got [3]"));
  CHECK_THROWS_WITH(quat_to_matrix(torch::ones({4}, torch::kInt64)),
                    Catch::Contains("must be float32 or float64"));
}

TEST_CASE("sign continuity makes consecutive dots non-negative without changing rotations",
          "[geometry]") {
  torch::manual_seed(3);
  const int64_t T = 200, B = 3;
  // A smooth motion (angle up to ~5 rad about a fixed axis per batch), then random sign flips.
  auto t = torch::arange(T, torch::kFloat64).view({T, 1, 1}) * 0.025;
  auto axes = torch::randn({1, B, 3}, torch::kFloat64);
  axes = axes / axes.norm(2, {-1}, true);
  auto smooth = torch::cat({t.cos().expand({T, B, 1}), t.sin() * axes}, -1);  // [T, B, 4]
  auto flips = torch::where(torch::rand({T, B, 1}) < 0.4, -1.0, 1.0).to(torch::kFloat64);
  auto q = smooth * flips;
  auto fixed = quat_fix_sign_continuity(q, 0);
  auto dots = (fixed.narrow(0, 1, T - 1) * fixed.narrow(0, 0, T - 1)).sum(-1);
  CHECK(dots.min().item<double>() >= 0);
  CHECK(max_err(fixed[0], q[0]) == 0);        // first frame kept
  CHECK(max_err(fixed.abs(), q.abs()) == 0);  // only signs change
  CHECK(max_err(quat_to_matrix(fixed), quat_to_matrix(q)) < 1e-15);
  // The smooth sequence crosses w < 0 (angle > pi) and is restored up to one global sign.
  CHECK(max_err(fixed * (fixed[0] * smooth[0]).sum(-1, true).sign(), smooth) == 0);
  // Time along another dim.
  auto fixed_t1 = quat_fix_sign_continuity(q.transpose(0, 1), 1);
  CHECK(max_err(fixed_t1.transpose(0, 1), fixed) == 0);
  CHECK(max_err(quat_fix_sign_continuity(q, -3), fixed) == 0);
  CHECK_THROWS_WITH(quat_fix_sign_continuity(q, 2), Catch::Contains("not a leading dim"));
}

TEST_CASE("SLERP: endpoints, hand-computed midpoints, shortest path, stability", "[geometry]") {
  const double c45 = std::sqrt(0.5);
  auto identity = t64({1, 0, 0, 0});
  auto z90 = t64({c45, 0, 0, c45});
  // Hand values: 45° about z is (cos 22.5°, 0, 0, sin 22.5°); 22.5° is (cos 11.25°, ...,
  // sin 11.25°).
  auto z45 = t64({0.92387953251128674, 0, 0, 0.38268343236508977});
  auto z22 = t64({0.98078528040323043, 0, 0, 0.19509032201612825});
  CHECK(max_err(quat_slerp(identity, z90, t64({0.5})), z45) < 1e-15);
  CHECK(max_err(quat_slerp(identity, z90, t64({0.25})), z22) < 1e-15);
  // Opposite hemisphere: -z90 is the same rotation; the short way still passes through +45°.
  CHECK(max_err(quat_slerp(identity, -z90, t64({0.5})), z45) < 1e-15);
  // 60° and -(100°) about x: shortest path midpoint is 80° about x.
  Quat x60 = axis_angle_quat(1, 0, 0, kPi / 3), x100 = axis_angle_quat(1, 0, 0, 5 * kPi / 9);
  Quat x80 = axis_angle_quat(1, 0, 0, 4 * kPi / 9);
  CHECK(
      max_err(quat_slerp(t64({x60[0], x60[1], 0, 0}), t64({-x100[0], -x100[1], 0, 0}), t64({0.5})),
              t64({x80[0], x80[1], 0, 0})) < 1e-15);

  torch::manual_seed(8);
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const double tol = dtype == torch::kFloat64 ? 1e-12 : 1e-6;
    INFO(dtype);
    auto q0 = quat_normalize(torch::randn({2000, 4}, dtype));
    auto q1 = quat_normalize(torch::randn({2000, 4}, dtype));
    auto zeros = torch::zeros({2000}, dtype), ones = torch::ones({2000}, dtype);
    auto s = (q0 * q1).sum(-1, true).sign();
    CHECK(max_err(quat_slerp(q0, q1, zeros), q0) < tol);
    CHECK(max_err(quat_slerp(q0, q1, ones), q1 * s) < tol);
    CHECK(quat_slerp(q0, q1, zeros).scalar_type() == dtype);
    // Constant angular speed along the short arc: angle(q0, slerp(t)) = t * angle(q0, q1).
    auto tt = torch::rand({2000}, dtype);
    auto qt = quat_slerp(q0, q1, tt);
    auto angle = [](const Tensor& a, const Tensor& b) {
      auto d = quat_multiply(quat_conjugate(a), b).to(torch::kFloat64);
      return 2.0 * torch::atan2(d.narrow(-1, 1, 3).norm(2, {-1}), d.select(-1, 0).abs());
    };
    CHECK(max_err(angle(q0, qt), tt.to(torch::kFloat64) * angle(q0, q1)) < 100 * tol);
    CHECK(max_err(angle(q0, qt) + angle(qt, q1), angle(q0, q1)) < 100 * tol);
    // t as [..., 1] gives the same as t as [...].
    CHECK(max_err(quat_slerp(q0, q1, tt.unsqueeze(-1)), qt) == 0);

    // Near-antipodal rotations: angle pi - 1e-7 about x (quaternion dot ~ 5e-8).
    const double big = kPi - 1e-7;
    auto qb = torch::tensor({std::cos(big / 2), std::sin(big / 2), 0.0, 0.0}, dtype);
    auto id = identity.to(dtype);
    auto steps = torch::linspace(0, 1, 11, dtype);
    auto path = quat_slerp(id, qb, steps);
    REQUIRE(path.sizes() == torch::IntArrayRef({11, 4}));
    CHECK(torch::isfinite(path).all().item<bool>());
    CHECK(max_err(path.norm(2, {-1}), torch::ones({11})) < tol);
    CHECK(max_err(path[0], id) < tol);
    CHECK(max_err(path[10], qb) < tol);
    auto mid = torch::tensor({std::cos(big / 4), std::sin(big / 4), 0.0, 0.0}, dtype);
    CHECK(max_err(path[5], mid) < tol);
    // Exactly pi apart (dot 0): still unit and through a valid half-way rotation.
    auto x180 = torch::tensor({0.0, 1.0, 0.0, 0.0}, dtype);
    auto h = quat_slerp(id, x180, steps);
    CHECK(max_err(h.norm(2, {-1}), torch::ones({11})) < tol);
    CHECK(max_err(h[5], torch::tensor({c45, c45, 0.0, 0.0}, dtype)) < tol);
    // Near-antipodal quaternions (q1 ~ -q0) are nearly the same rotation: stays near q0.
    auto q0r = q0.narrow(0, 0, 100);
    auto tiny = torch::tensor({std::cos(5e-8), 0.0, std::sin(5e-8), 0.0}, dtype);
    auto q1r = -quat_multiply(q0r, tiny);
    auto r = quat_slerp(q0r, q1r, steps.view({11, 1, 1}));
    REQUIRE(r.sizes() == torch::IntArrayRef({11, 100, 4}));
    CHECK(torch::isfinite(r).all().item<bool>());
    CHECK(max_err(r.norm(2, {-1}), torch::ones({11, 100})) < tol);
    CHECK(max_err(r[0], q0r) < tol);
    CHECK(max_err(r[10], -q1r) < tol);
    CHECK(quat_err(r[5], q0r) < 1e-6);

    // Nearly identical and identical inputs: finite, unit, between the endpoints.
    for (double eps : {0.0, 1e-12, 1e-9, 1e-6}) {
      auto d = torch::tensor({std::cos(eps / 2), std::sin(eps / 2), 0.0, 0.0}, dtype);
      auto q1n = quat_multiply(q0r, d);
      auto rn = quat_slerp(q0r, q1n, steps.view({11, 1, 1}));
      CHECK(torch::isfinite(rn).all().item<bool>());
      CHECK(max_err(rn.norm(2, {-1}), torch::ones({11, 100})) < tol);
      CHECK(max_err(rn[0], q0r) < tol);
      CHECK(max_err(rn[10], q1n) < tol);
      CHECK(max_err(rn[5], quat_normalize(q0r + q1n)) < tol);
    }
  }
}

TEST_CASE("6D keeps the first two columns and Gram-Schmidt gives proper rotations", "[geometry]") {
  torch::manual_seed(21);
  auto raw = torch::randn({10000, 6}, torch::kFloat32);  // not orthogonal, not unit
  auto m = sixd_to_matrix(raw);
  REQUIRE(m.sizes() == torch::IntArrayRef({10000, 3, 3}));
  CHECK(m.scalar_type() == torch::kFloat32);
  auto rtr = torch::matmul(m.transpose(-1, -2), m);
  CHECK(max_err(rtr, torch::eye(3).expand({10000, 3, 3})) < 1e-6);
  // det = c0 · (c1 × c2), written out.
  auto c = [&](int col, int row) { return m.select(-1, col).select(-1, row); };
  auto det = c(0, 0) * (c(1, 1) * c(2, 2) - c(1, 2) * c(2, 1)) -
             c(0, 1) * (c(1, 0) * c(2, 2) - c(1, 2) * c(2, 0)) +
             c(0, 2) * (c(1, 0) * c(2, 1) - c(1, 1) * c(2, 0));
  CHECK(max_err(det, torch::ones({10000})) < 1e-6);
  // Column convention: column 0 = normalise(a1), column 1 in span(a1, a2) on a2's side.
  auto a1 = raw.narrow(-1, 0, 3), a2 = raw.narrow(-1, 3, 3);
  CHECK(max_err(m.select(-1, 0), a1 / a1.norm(2, {-1}, true)) < 1e-6);
  CHECK((m.select(-1, 1) * a2).sum(-1).min().item<float>() > 0);
  CHECK(max_err((m.select(-1, 2) * a2).sum(-1), torch::zeros({10000})) < 1e-5);
  // matrix_to_sixd is [R[:,0], R[:,1]] and sixd_to_matrix inverts it.
  auto r = quat_to_matrix(sample_quats());
  auto sixd = matrix_to_sixd(r);
  CHECK(max_err(sixd.narrow(-1, 0, 3), r.select(-1, 0)) == 0);
  CHECK(max_err(sixd.narrow(-1, 3, 3), r.select(-1, 1)) == 0);
  CHECK(max_err(sixd_to_matrix(sixd), r) < 1e-14);
  CHECK(max_err(sixd_to_matrix(t64({2, 0, 0, 3, 5, 0})), torch::eye(3, torch::kFloat64)) == 0);
}

TEST_CASE("forward kinematics of a hand-built 3-joint chain", "[geometry]") {
  const double h = std::sqrt(0.5);
  // Root: 90° about z; joint 1: 90° about x; joint 2: 90° about y.
  auto local = t64({h, 0, 0, h, h, h, 0, 0, h, 0, h, 0}).view({3, 4});
  // The root's offset must be ignored (replaced by the root position).
  auto offsets = t64({100, 100, 100, 0, 1, 0, 0, 0, 2}).view({3, 3});
  auto root = t64({1, 2, 3});
  auto fk = forward_kinematics(local, offsets, root, {-1, 0, 1});
  // By hand: Rz90 (0,1,0) = (-1,0,0) -> p1 = (0,2,3).
  // G1 = Rz90 Rx90 = [[0,0,1],[1,0,0],[0,1,0]] = quat (.5,.5,.5,.5); G1 (0,0,2) = (2,0,0) -> p2 =
  // (2,2,3). G2 = G1 Ry90 = [[-1,0,0],[0,0,1],[0,1,0]] = 180° about (0,1,1)/√2 = quat (0, 0, h, h).
  CHECK(max_err(fk.global_positions, t64({1, 2, 3, 0, 2, 3, 2, 2, 3}).view({3, 3})) < 1e-15);
  CHECK(max_err(fk.global_rotations, t64({h, 0, 0, h, .5, .5, .5, .5, 0, 0, h, h}).view({3, 4})) <
        1e-15);

  // Branching: joint 3 under joint 2 and joint 4 under joint 1, both with offset (1,0,0).
  // p3 = p2 + G2 (1,0,0) = (2,2,3) + (-1,0,0); p4 = p1 + G1 (1,0,0) = (0,2,3) + (0,1,0).
  auto local5 = torch::cat({local, t64({1, 0, 0, 0, 1, 0, 0, 0}).view({2, 4})}, 0);
  auto offsets5 = torch::cat({offsets, t64({1, 0, 0, 1, 0, 0}).view({2, 3})}, 0);
  auto fk5 = forward_kinematics(local5, offsets5, root, {-1, 0, 1, 2, 1});
  CHECK(max_err(fk5.global_positions.narrow(0, 3, 2), t64({1, 2, 3, 0, 3, 3}).view({2, 3})) <
        1e-15);

  // float32 and errors on malformed skeletons.
  auto fk32 = forward_kinematics(local.to(torch::kFloat32), offsets.to(torch::kFloat32),
                                 root.to(torch::kFloat32), {-1, 0, 1});
  CHECK(fk32.global_positions.scalar_type() == torch::kFloat32);
  CHECK(max_err(fk32.global_positions, fk.global_positions) < 1e-6);
  CHECK_THROWS_WITH(forward_kinematics(local, offsets, root, {0, 0, 1}),
                    Catch::Contains("parents[0] must be -1, got 0"));
  CHECK_THROWS_WITH(forward_kinematics(local, offsets, root, {-1, 2, 1}),
                    Catch::Contains("parents[1] = 2 must be in [0, 1)"));
  CHECK_THROWS_WITH(forward_kinematics(local, offsets, root, {-1, 0}),
                    Catch::Contains("2 parents for 3 joints"));
  CHECK_THROWS_WITH(forward_kinematics(local, offsets.narrow(0, 0, 2), root, {-1, 0, 1}),
                    Catch::Contains("do not match 3 joints"));
  CHECK_THROWS_AS(forward_kinematics(local, offsets, t64({1, 2}), {-1, 0, 1}),
                  std::invalid_argument);
}

TEST_CASE("a [2,3,4] batch gives the same as looping over its elements", "[geometry]") {
  torch::manual_seed(99);
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    INFO(dtype);
    const double tol = dtype == torch::kFloat64 ? 1e-13 : 1e-6;
    auto q = quat_normalize(torch::randn({2, 3, 4, 4}, dtype));
    auto q1 = quat_normalize(torch::randn({2, 3, 4, 4}, dtype));
    auto v = torch::randn({2, 3, 4, 3}, dtype);
    auto e = torch::randn({2, 3, 4, 3}, dtype);
    auto s6 = torch::randn({2, 3, 4, 6}, dtype);
    auto t = torch::rand({2, 3, 4}, dtype);
    auto m = quat_to_matrix(q);

    struct Case {
      const char* name;
      std::function<Tensor(int64_t, int64_t, int64_t, bool)> f;  // batched when the bool is true
    };
    auto pick = [](const Tensor& x, bool all, int64_t i, int64_t j, int64_t k) {
      return all ? x : x[i][j][k];
    };
    std::vector<Case> cases = {
        {"quat_normalize",
         [&](auto i, auto j, auto k, bool b) { return quat_normalize(pick(q, b, i, j, k)); }},
        {"quat_conjugate",
         [&](auto i, auto j, auto k, bool b) { return quat_conjugate(pick(q, b, i, j, k)); }},
        {"quat_multiply",
         [&](auto i, auto j, auto k, bool b) {
           return quat_multiply(pick(q, b, i, j, k), pick(q1, b, i, j, k));
         }},
        {"quat_rotate",
         [&](auto i, auto j, auto k, bool b) {
           return quat_rotate(pick(q, b, i, j, k), pick(v, b, i, j, k));
         }},
        {"quat_slerp",
         [&](auto i, auto j, auto k, bool b) {
           return quat_slerp(pick(q, b, i, j, k), pick(q1, b, i, j, k), pick(t, b, i, j, k));
         }},
        {"quat_to_matrix",
         [&](auto i, auto j, auto k, bool b) { return quat_to_matrix(pick(q, b, i, j, k)); }},
        {"matrix_to_quat",
         [&](auto i, auto j, auto k, bool b) { return matrix_to_quat(pick(m, b, i, j, k)); }},
        {"matrix_to_sixd",
         [&](auto i, auto j, auto k, bool b) { return matrix_to_sixd(pick(m, b, i, j, k)); }},
        {"sixd_to_matrix",
         [&](auto i, auto j, auto k, bool b) { return sixd_to_matrix(pick(s6, b, i, j, k)); }},
        {"quat_to_sixd",
         [&](auto i, auto j, auto k, bool b) { return quat_to_sixd(pick(q, b, i, j, k)); }},
        {"sixd_to_quat",
         [&](auto i, auto j, auto k, bool b) { return sixd_to_quat(pick(s6, b, i, j, k)); }},
        {"axis_angle_to_quat",
         [&](auto i, auto j, auto k, bool b) { return axis_angle_to_quat(pick(v, b, i, j, k)); }},
        {"quat_to_axis_angle",
         [&](auto i, auto j, auto k, bool b) { return quat_to_axis_angle(pick(q, b, i, j, k)); }},
        {"axis_angle_to_matrix",
         [&](auto i, auto j, auto k, bool b) { return axis_angle_to_matrix(pick(v, b, i, j, k)); }},
        {"matrix_to_axis_angle",
         [&](auto i, auto j, auto k, bool b) { return matrix_to_axis_angle(pick(m, b, i, j, k)); }},
    };
    for (const auto& oc : kOrders) {
      auto o = oc.order;
      cases.push_back({"euler_to_matrix", [&, o](auto i, auto j, auto k, bool b) {
                         return euler_to_matrix(pick(e, b, i, j, k), o);
                       }});
      cases.push_back({"matrix_to_euler", [&, o](auto i, auto j, auto k, bool b) {
                         return matrix_to_euler(pick(m, b, i, j, k), o);
                       }});
      cases.push_back({"euler_to_quat", [&, o](auto i, auto j, auto k, bool b) {
                         return euler_to_quat(pick(e, b, i, j, k), o);
                       }});
      cases.push_back({"quat_to_euler", [&, o](auto i, auto j, auto k, bool b) {
                         return quat_to_euler(pick(q, b, i, j, k), o);
                       }});
    }
    for (const auto& c : cases) {
      INFO(c.name);
      auto batched = c.f(0, 0, 0, true);
      REQUIRE(batched.size(0) == 2);
      REQUIRE(batched.size(1) == 3);
      REQUIRE(batched.size(2) == 4);
      CHECK(batched.scalar_type() == dtype);
      double err = 0;
      for (int64_t i = 0; i < 2; ++i)
        for (int64_t j = 0; j < 3; ++j)
          for (int64_t k = 0; k < 4; ++k)
            err = std::max(err, max_err(batched[i][j][k], c.f(i, j, k, false)));
      CHECK(err < tol);
    }

    // FK over leading dims [2,3] (J = 4), with shared and with batched offsets.
    std::vector<int64_t> parents = {-1, 0, 1, 1};
    auto offsets = torch::randn({4, 3}, dtype);
    auto offsets_b = torch::randn({2, 3, 4, 3}, dtype);
    auto root = torch::randn({2, 3, 3}, dtype);
    auto fk = forward_kinematics(q, offsets, root, parents);
    auto fkb = forward_kinematics(q, offsets_b, root, parents);
    REQUIRE(fk.global_positions.sizes() == torch::IntArrayRef({2, 3, 4, 3}));
    REQUIRE(fk.global_rotations.sizes() == torch::IntArrayRef({2, 3, 4, 4}));
    double err = 0;
    for (int64_t i = 0; i < 2; ++i) {
      for (int64_t j = 0; j < 3; ++j) {
        auto one = forward_kinematics(q[i][j], offsets, root[i][j], parents);
        auto oneb = forward_kinematics(q[i][j], offsets_b[i][j], root[i][j], parents);
        err = std::max({err, max_err(fk.global_positions[i][j], one.global_positions),
                        max_err(fk.global_rotations[i][j], one.global_rotations),
                        max_err(fkb.global_positions[i][j], oneb.global_positions)});
      }
    }
    CHECK(err < tol);
    // A root position shared by the whole batch broadcasts too.
    auto fk_shared_root = forward_kinematics(q, offsets, root[0][0], parents);
    CHECK(max_err(fk_shared_root.global_positions[1][2],
                  forward_kinematics(q[1][2], offsets, root[0][0], parents).global_positions) <
          tol);
  }
}

TEST_CASE("gradients stay finite at the special points", "[geometry]") {
  auto finite_grad = [](const Tensor& x, const std::function<Tensor(const Tensor&)>& f) {
    auto leaf = x.detach().clone().set_requires_grad(true);
    f(leaf).sum().backward();
    return torch::isfinite(leaf.grad()).all().item<bool>();
  };
  const double h = std::sqrt(0.5);
  auto specials = t64({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, h, h, 0, 0}).view({5, 4});
  auto special_m = quat_to_matrix(specials);
  CHECK(finite_grad(special_m, [](const Tensor& m) { return matrix_to_quat(m); }));
  CHECK(finite_grad(special_m, [](const Tensor& m) { return matrix_to_axis_angle(m); }));
  CHECK(finite_grad(matrix_to_sixd(special_m), [](const Tensor& x) { return sixd_to_matrix(x); }));
  CHECK(finite_grad(matrix_to_sixd(special_m), [](const Tensor& x) { return sixd_to_quat(x); }));
  CHECK(finite_grad(specials, [](const Tensor& q) { return quat_to_axis_angle(q); }));
  CHECK(finite_grad(torch::zeros({2, 3}, torch::kFloat64),
                    [](const Tensor& aa) { return axis_angle_to_quat(aa); }));
  // Identical, antipodal and pi-apart SLERP inputs.
  auto half = torch::full({5}, 0.5, torch::kFloat64);
  CHECK(finite_grad(specials, [&](const Tensor& q) { return quat_slerp(q, specials, half); }));
  CHECK(finite_grad(specials, [&](const Tensor& q) { return quat_slerp(q, -specials, half); }));
  CHECK(finite_grad(specials, [&](const Tensor& q) { return quat_slerp(specials[0], q, half); }));
  // Exactly locked matrices (entries exactly 0) for every order.
  for (const auto& oc : kOrders) {
    INFO(oc.name);
    Mat3 m = matmul3(elementary(oc.axes[0], 0.3), elementary(oc.axes[1], kPi / 2));
    auto mt = torch::empty({3, 3}, torch::kFloat64);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) mt[i][j] = std::abs(m[i][j]) < 1e-12 ? 0.0 : m[i][j];
    CHECK(finite_grad(mt, [&](const Tensor& x) { return matrix_to_euler(x, oc.order); }));
  }
}

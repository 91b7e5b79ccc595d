// aislib.geometry: rotation conversions and forward kinematics on torch tensors (no copies; any
// leading dims; float32 or float64, returned in the input's dtype).
#include "aislib/geometry/kinematics.h"
#include "aislib/geometry/rotations.h"
#include "common.h"
#include "register.h"

namespace aislib::bindings {
namespace {

namespace g = aislib::geometry;
using Fn = at::Tensor (*)(const at::Tensor&);

/// A unary conversion [..., in] -> [..., out] with its argument checked.
void def_unary(py::module_& m, const char* name, Fn fn, std::vector<std::string> in,
               const char* arg, const std::string& doc) {
  m.def(
      name,
      [fn, in, arg](const at::Tensor& x) {
        ShapeCheck check;
        std::vector<std::string> dims{"..."};
        dims.insert(dims.end(), in.begin(), in.end());
        check(x, arg, dims, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return fn(x);
      },
      py::arg(arg), doc.c_str());
}

using EulerFn = at::Tensor (*)(const at::Tensor&, g::EulerOrder);

void def_euler(py::module_& m, const char* name, EulerFn fn, std::vector<std::string> in,
               const char* arg, const std::string& doc) {
  m.def(
      name,
      [fn, in, arg](const at::Tensor& x, const std::string& order) {
        ShapeCheck check;
        std::vector<std::string> dims{"..."};
        dims.insert(dims.end(), in.begin(), in.end());
        check(x, arg, dims, DtypeKind::kFloat);
        const auto o = g::parse_euler_order(order);
        py::gil_scoped_release release;
        return fn(x, o);
      },
      py::arg(arg), py::arg("order"),
      (doc + " order: 'XYZ' ... 'ZYX' (intrinsic, BVH channel order; angles in radians).").c_str());
}

}  // namespace

void register_geometry(py::module_& root) {
  auto m = root.def_submodule(
      "geometry",
      "Rotation math on torch tensors: quaternions w-first (Hamilton product), matrices acting on "
      "column vectors, Euler angles in radians (intrinsic, BVH channel order), 6D = the first two "
      "columns of R. Every function accepts any leading dims and float32/float64.");

  def_unary(m, "quat_normalize", &g::quat_normalize, {"4"}, "q", "q [..., 4] -> [..., 4] unit.");
  def_unary(m, "quat_conjugate", &g::quat_conjugate, {"4"}, "q", "q [..., 4] -> [..., 4].");
  m.def(
      "quat_multiply",
      [](const at::Tensor& a, const at::Tensor& b) {
        ShapeCheck check;
        check(a, "a", {"...", "4"}, DtypeKind::kFloat);
        check(b, "b", {"...", "4"}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return g::quat_multiply(a, b);
      },
      py::arg("a"), py::arg("b"), "Hamilton product a ⊗ b: [..., 4] x [..., 4] -> [..., 4].");
  m.def(
      "quat_rotate",
      [](const at::Tensor& q, const at::Tensor& v) {
        ShapeCheck check;
        check(q, "q", {"...", "4"}, DtypeKind::kFloat);
        check(v, "v", {"...", "3"}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return g::quat_rotate(q, v);
      },
      py::arg("q"), py::arg("v"), "Rotates vectors v [..., 3] by unit quaternions q [..., 4].");
  m.def(
      "quat_fix_sign_continuity",
      [](const at::Tensor& q, int64_t time_dim) {
        ShapeCheck check;
        check(q, "q", {"...", "4"}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return g::quat_fix_sign_continuity(q, time_dim);
      },
      py::arg("q"), py::arg("time_dim") = 0,
      "Flips q[t] so that dot(q[t], q[t-1]) >= 0 along time_dim (q[0] kept). q [..., 4].");
  m.def(
      "quat_slerp",
      [](const at::Tensor& q0, const at::Tensor& q1, const at::Tensor& t) {
        ShapeCheck check;
        check(q0, "q0", {"...", "4"}, DtypeKind::kFloat);
        check(q1, "q1", {"...", "4"}, DtypeKind::kFloat);
        check(t, "t", {"..."}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return g::quat_slerp(q0, q1, t);
      },
      py::arg("q0"), py::arg("q1"), py::arg("t"),
      "Shortest-path SLERP of unit quaternions [..., 4]; t is [..., 1] or [...]. Normalised.");

  def_unary(m, "quat_to_matrix", &g::quat_to_matrix, {"4"}, "q", "q [..., 4] -> [..., 3, 3].");
  def_unary(m, "matrix_to_quat", &g::matrix_to_quat, {"3", "3"}, "m",
            "m [..., 3, 3] -> unit q [..., 4] with w >= 0.");
  def_euler(m, "euler_to_matrix", &g::euler_to_matrix, {"3"}, "angles",
            "angles [..., 3] -> [..., 3, 3].");
  def_euler(m, "matrix_to_euler", &g::matrix_to_euler, {"3", "3"}, "m",
            "m [..., 3, 3] -> angles [..., 3].");
  def_euler(m, "euler_to_quat", &g::euler_to_quat, {"3"}, "angles",
            "angles [..., 3] -> q [..., 4].");
  def_euler(m, "quat_to_euler", &g::quat_to_euler, {"4"}, "q", "q [..., 4] -> angles [..., 3].");
  def_unary(m, "matrix_to_sixd", &g::matrix_to_sixd, {"3", "3"}, "m",
            "m [..., 3, 3] -> 6D [..., 6] (columns 0 and 1).");
  def_unary(m, "sixd_to_matrix", &g::sixd_to_matrix, {"6"}, "sixd",
            "6D [..., 6] -> [..., 3, 3] (Gram-Schmidt: orthonormal, det +1).");
  def_unary(m, "quat_to_sixd", &g::quat_to_sixd, {"4"}, "q", "q [..., 4] -> 6D [..., 6].");
  def_unary(m, "sixd_to_quat", &g::sixd_to_quat, {"6"}, "sixd", "6D [..., 6] -> q [..., 4].");
  def_unary(m, "axis_angle_to_quat", &g::axis_angle_to_quat, {"3"}, "aa",
            "axis-angle [..., 3] (direction = axis, norm = angle) -> q [..., 4].");
  def_unary(m, "quat_to_axis_angle", &g::quat_to_axis_angle, {"4"}, "q",
            "q [..., 4] -> axis-angle [..., 3], angle in [0, pi].");
  def_unary(m, "axis_angle_to_matrix", &g::axis_angle_to_matrix, {"3"}, "aa",
            "axis-angle [..., 3] -> [..., 3, 3].");
  def_unary(m, "matrix_to_axis_angle", &g::matrix_to_axis_angle, {"3", "3"}, "m",
            "m [..., 3, 3] -> axis-angle [..., 3].");

  m.def(
      "forward_kinematics",
      [](const at::Tensor& local_rotations, const at::Tensor& offsets,
         const at::Tensor& root_positions, const std::vector<int64_t>& parents) {
        ShapeCheck check;
        check.bind("J", static_cast<int64_t>(parents.size()), "the number of parents");
        check(local_rotations, "local_rotations", {"...", "J", "4"}, DtypeKind::kFloat);
        check(offsets, "offsets", {"...", "J", "3"}, DtypeKind::kFloat);
        check(root_positions, "root_positions", {"...", "3"}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        auto r = g::forward_kinematics(local_rotations, offsets, root_positions, parents);
        return std::make_pair(r.global_rotations, r.global_positions);
      },
      py::arg("local_rotations"), py::arg("offsets"), py::arg("root_positions"), py::arg("parents"),
      "Forward kinematics. local_rotations [..., J, 4] quaternions, offsets [J, 3] or [..., J, 3] "
      "(BVH OFFSETs; the root's is replaced by root_positions), root_positions [..., 3], parents: "
      "J "
      "ints with parents[0] == -1 and parents[j] < j. Returns (global_rotations [..., J, 4], "
      "global_positions [..., J, 3]).");
  m.def("euler_orders",
        []() { return std::vector<std::string>{"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}; });
}

}  // namespace aislib::bindings

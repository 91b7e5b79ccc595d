// aislib.io: BVH and Blender F-curve (*.keys.json) files, read and written by the C++ readers.
#include <cstring>

#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "common.h"
#include "register.h"

namespace aislib::bindings {

void register_io(py::module_& root) {
  auto m = root.def_submodule("io", "BVH and Blender F-curve files (values as in the files).");
  namespace io = aislib::io;

  py::enum_<io::BvhChannel>(m, "BvhChannel")
      .value("Xposition", io::BvhChannel::kXposition)
      .value("Yposition", io::BvhChannel::kYposition)
      .value("Zposition", io::BvhChannel::kZposition)
      .value("Xrotation", io::BvhChannel::kXrotation)
      .value("Yrotation", io::BvhChannel::kYrotation)
      .value("Zrotation", io::BvhChannel::kZrotation);

  py::class_<io::BvhJoint>(m, "BvhJoint", "One joint of a BVH hierarchy.")
      .def(py::init<>())
      .def_readwrite("name", &io::BvhJoint::name)
      .def_readwrite("parent", &io::BvhJoint::parent, "index into BvhClip.joints, -1 for a root")
      .def_readwrite("offset", &io::BvhJoint::offset)
      .def_readwrite("channels", &io::BvhJoint::channels)
      .def_readwrite("has_end_site", &io::BvhJoint::has_end_site)
      .def_readwrite("end_site", &io::BvhJoint::end_site)
      .def("__repr__", [](const io::BvhJoint& j) {
        return "BvhJoint('" + j.name + "', parent=" + std::to_string(j.parent) + ", " +
               std::to_string(j.channels.size()) + " channels)";
      });

  py::class_<io::BvhClip>(m, "BvhClip", "A BVH file: joints (depth-first) and channel values.")
      .def(py::init<>())
      .def_readwrite("name", &io::BvhClip::name)
      .def_readwrite("joints", &io::BvhClip::joints)
      .def_readwrite("frame_time", &io::BvhClip::frame_time)
      .def_readwrite("num_frames", &io::BvhClip::num_frames)
      .def_property(
          "motion",
          [](const io::BvhClip& c) {
            auto t = torch::empty({c.num_frames, c.num_channels()}, at::kDouble);
            if (!c.motion.empty()) {
              std::memcpy(t.data_ptr<double>(), c.motion.data(), c.motion.size() * sizeof(double));
            }
            return t;
          },
          [](io::BvhClip& c, const at::Tensor& t) {
            ShapeCheck check;
            check.bind("C", c.num_channels(), "the number of channels of the joints");
            check(t, "motion", {"F", "C"}, DtypeKind::kFloat);
            auto d = t.to(at::kDouble).contiguous();
            c.motion.assign(d.data_ptr<double>(), d.data_ptr<double>() + d.numel());
            c.num_frames = static_cast<int>(t.size(0));
          },
          "Channel values [num_frames, num_channels] float64 in file units (degrees); a copy "
          "(the C++ side stores plain doubles). Assigning sets num_frames too.")
      .def("num_channels", &io::BvhClip::num_channels)
      .def("channel_offset", &io::BvhClip::channel_offset, py::arg("joint"))
      .def("fps", &io::BvhClip::fps)
      .def("find_joint", &io::BvhClip::find_joint, py::arg("name"));

  m.def(
      "read_bvh",
      [](const std::string& path, bool strict) {
        io::BvhReadOptions o;
        o.frame_count_policy =
            strict ? io::FrameCountPolicy::kStrict : io::FrameCountPolicy::kTrust;
        return io::read_bvh(path, o);
      },
      py::arg("path"), py::arg("strict_frame_count") = false,
      py::call_guard<py::gil_scoped_release>(),
      "Reads a BVH file; aislib.ParseError (file:line: what) on malformed text. With "
      "strict_frame_count a Frames: header that disagrees with the frame lines is an error.");
  m.def(
      "parse_bvh",
      [](const std::string& text, const std::string& source) {
        return io::parse_bvh(text, source);
      },
      py::arg("text"), py::arg("source") = "<string>", py::call_guard<py::gil_scoped_release>());
  m.def("format_bvh", &io::format_bvh, py::arg("clip"), py::call_guard<py::gil_scoped_release>(),
        "BVH text of a clip (tabs, LF).");
  m.def("write_bvh", &io::write_bvh, py::arg("clip"), py::arg("path"),
        py::call_guard<py::gil_scoped_release>());

  py::enum_<io::KeyInterpolation>(m, "KeyInterpolation")
      .value("CONSTANT", io::KeyInterpolation::kConstant)
      .value("LINEAR", io::KeyInterpolation::kLinear)
      .value("BEZIER", io::KeyInterpolation::kBezier);
  py::enum_<io::CurveExtrapolation>(m, "CurveExtrapolation")
      .value("CONSTANT", io::CurveExtrapolation::kConstant)
      .value("LINEAR", io::CurveExtrapolation::kLinear);

  py::class_<io::CurveKey>(m, "CurveKey", "One key of an F-curve.")
      .def(py::init<>())
      .def_readwrite("frame", &io::CurveKey::frame)
      .def_readwrite("value", &io::CurveKey::value)
      .def_readwrite("interpolation", &io::CurveKey::interpolation)
      .def_readwrite("handle_left", &io::CurveKey::handle_left, "(frame, value)")
      .def_readwrite("handle_right", &io::CurveKey::handle_right, "(frame, value)")
      .def_readwrite("handle_left_type", &io::CurveKey::handle_left_type)
      .def_readwrite("handle_right_type", &io::CurveKey::handle_right_type)
      .def_readwrite("easing", &io::CurveKey::easing)
      .def("__eq__", [](const io::CurveKey& a, const io::CurveKey& b) { return a == b; });

  py::class_<io::FCurve>(m, "FCurve", "A Blender F-curve: data_path[array_index] over frames.")
      .def(py::init<>())
      .def_readwrite("data_path", &io::FCurve::data_path)
      .def_readwrite("array_index", &io::FCurve::array_index)
      .def_readwrite("group", &io::FCurve::group)
      .def_readwrite("extrapolation", &io::FCurve::extrapolation)
      .def_readwrite("keys", &io::FCurve::keys)
      .def("evaluate", &io::FCurve::evaluate, py::arg("frame"),
           "The curve's value at a (fractional) frame, as Blender evaluates it.")
      .def(
          "sample",
          [](const io::FCurve& c, int start, int end) {
            const auto v = io::sample(c, start, end);
            return torch::tensor(v, at::kDouble);
          },
          py::arg("start"), py::arg("end"),
          "Values at every integer frame start..end (inclusive) as a float64 tensor.")
      .def("__eq__", [](const io::FCurve& a, const io::FCurve& b) { return a == b; });

  py::class_<io::CurveClip>(m, "CurveClip", "A *.keys.json file: one action's F-curves.")
      .def(py::init<>())
      .def_readwrite("name", &io::CurveClip::name)
      .def_readwrite("source", &io::CurveClip::source)
      .def_readwrite("source_blend", &io::CurveClip::source_blend)
      .def_readwrite("fps", &io::CurveClip::fps)
      .def_readwrite("frame_start", &io::CurveClip::frame_start)
      .def_readwrite("frame_end", &io::CurveClip::frame_end)
      .def_readwrite("curves", &io::CurveClip::curves)
      .def_readwrite("key_frames", &io::CurveClip::key_frames,
                     "every keyed integer frame relative to frame_start (the production schedule)")
      .def("num_frames", &io::CurveClip::num_frames)
      .def(
          "find_curve",
          [](const io::CurveClip& c, const std::string& path, int index) -> py::object {
            const auto* f = io::find_curve(c, path, index);
            return f ? py::cast(*f) : py::none();
          },
          py::arg("data_path"), py::arg("array_index"))
      .def(
          "sample",
          [](const io::CurveClip& c) {
            const auto v = io::sample_clip(c);
            auto t = torch::empty({static_cast<int64_t>(v.size()), c.num_frames()}, at::kDouble);
            for (size_t i = 0; i < v.size(); ++i) {
              std::memcpy(t[static_cast<int64_t>(i)].data_ptr<double>(), v[i].data(),
                          v[i].size() * sizeof(double));
            }
            return t;
          },
          "Every curve at every frame of the range: [num_curves, num_frames] float64.")
      .def("__eq__", [](const io::CurveClip& a, const io::CurveClip& b) { return a == b; });

  m.def("read_curves", &io::read_curves, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
        "Reads a *.keys.json file; errors name the file and the JSON path of the bad value.");
  m.def("parse_curves", &io::parse_curves, py::arg("text"), py::arg("source") = "<string>",
        py::call_guard<py::gil_scoped_release>());
  m.def("format_curves", &io::format_curves, py::arg("clip"),
        py::call_guard<py::gil_scoped_release>());
  m.def("write_curves", &io::write_curves, py::arg("clip"), py::arg("path"),
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace aislib::bindings

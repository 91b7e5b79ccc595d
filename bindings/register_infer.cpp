// aislib.infer: the in-betweening API for the Blender and Maya add-ons (docs/infer.md).
// Self-contained: a checkpoint path and either a pose tensor or a curve file's JSON text in, the
// dense result out.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <torch/python.h>

#include <set>

#include "aislib/core/error.h"
#include "aislib/infer/export.h"
#include "aislib/infer/inbetween.h"
#include "aislib/infer/input.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "aislib/rig/curve_paths.h"
#include "register.h"

namespace py = pybind11;

namespace aislib::bindings {
namespace {

py::dict result_dict(const infer::InferResult& r) {
  py::dict d;
  d["pose"] = r.clip.pose;
  d["discrete"] = r.clip.discrete.defined() ? py::cast(r.clip.discrete) : py::none();
  d["alpha"] = r.alpha.defined() ? py::cast(r.alpha) : py::none();
  d["beta"] = r.beta.defined() ? py::cast(r.beta) : py::none();
  d["keys"] = r.keys;
  d["seconds"] = r.seconds;
  return d;
}

py::dict inbetween_tensor(const infer::Inbetweener& model, const torch::Tensor& pose,
                          std::vector<int64_t> keys, const py::object& discrete,
                          const py::object& root) {
  rig::Clip clip;
  clip.name = "python";
  clip.schema = model.schema();
  if (pose.dim() != 2 || pose.size(1) != clip.schema.pose_dim()) {
    throw core::DataError("pose must be [N, D] with D = " + std::to_string(clip.schema.pose_dim()) +
                          " (the checkpoint's rig)");
  }
  clip.pose = pose.to(torch::kFloat).contiguous();
  const int64_t N = pose.size(0);
  clip.discrete = discrete.is_none() ? torch::zeros({N, clip.schema.discrete_dim()}, torch::kLong)
                                     : discrete.cast<torch::Tensor>().to(torch::kLong);
  clip.root_controller = root.is_none() ? rig::default_root_controller(clip.schema)
                                        : clip.schema.find_controller(root.cast<std::string>());
  if (!root.is_none() && clip.root_controller < 0) {
    throw core::DataError("no controller named '" + root.cast<std::string>() +
                          "' in the checkpoint's rig");
  }
  return result_dict(model.infer(clip, keys));
}

py::dict inbetween_curves(const infer::Inbetweener& model, const std::string& text,
                          py::object keys_obj, bool keys_only, double beta_threshold,
                          bool allow_missing, py::object previous_keys_obj, bool locality) {
  const auto curves = io::parse_curves(text, "<curves>");
  auto clip = infer::curves_on_rig(curves, model.schema(), allow_missing);
  std::vector<int64_t> keys =
      keys_obj.is_none() ? clip.production_keys : keys_obj.cast<std::vector<int64_t>>();
  infer::InferResult result;
  if (!previous_keys_obj.is_none() && locality) {
    // Retake: the previous run's keys give the previous result; the keys added since are fixes.
    const auto previous_keys = previous_keys_obj.cast<std::vector<int64_t>>();
    auto previous = model.infer(clip, previous_keys);
    std::set<int64_t> old(previous_keys.begin(), previous_keys.end());
    std::vector<infer::Fix> fixes;
    for (int64_t k : keys) {
      if (!old.count(k))
        fixes.push_back({k, clip.pose[k].clone(),
                         clip.discrete.size(1) ? clip.discrete[k].clone() : torch::Tensor()});
    }
    result = fixes.empty() ? previous : model.retake(clip, previous, fixes, true);
    if (result.keys != keys) {
      throw core::DataError(
          "locality retake: every previous keypose must still be a key (removed keys need a full "
          "run)");
    }
  } else {
    result = model.infer(clip, keys);
  }
  infer::ExportOptions eo;
  eo.keys_only = keys_only;
  eo.beta_threshold = beta_threshold;
  const auto out = infer::result_to_curves(result, &curves, eo);
  py::dict d;
  d["curves"] = io::format_curves(out);
  d["keys"] = result.keys;
  d["key_frames"] = out.key_frames;
  d["seconds"] = result.seconds;
  return d;
}

}  // namespace

void register_infer(py::module_& m) {
  auto sub = m.def_submodule("infer", "In-betweening with a trained checkpoint (docs/infer.md)");
  py::class_<infer::Inbetweener>(sub, "Inbetweener")
      .def(py::init<const std::string&>(), py::arg("checkpoint"))
      .def_property_readonly("head", &infer::Inbetweener::head_name)
      .def_property("window", &infer::Inbetweener::window, &infer::Inbetweener::set_window,
                    "frames per model window (0: the whole keypose span)")
      .def_property_readonly("pose_dim",
                             [](const infer::Inbetweener& b) { return b.schema().pose_dim(); })
      .def_property_readonly("controllers",
                             [](const infer::Inbetweener& b) {
                               std::vector<std::string> names;
                               for (const auto& c : b.schema().controllers())
                                 names.push_back(c.name);
                               return names;
                             })
      .def_property_readonly(
          "dimension_names",
          [](const infer::Inbetweener& b) { return b.schema().dimension_names(); })
      .def("schema_json", [](const infer::Inbetweener& b) { return b.schema().to_json().dump(); })
      .def("inbetween", &inbetween_tensor, py::arg("pose"), py::arg("keys"),
           py::arg("discrete") = py::none(), py::arg("root") = py::none(),
           "pose [N, D] (6D rotations, file units) and keys -> dict(pose, discrete, alpha, beta, "
           "keys, seconds)")
      .def("inbetween_curves", &inbetween_curves, py::arg("curves"), py::arg("keys") = py::none(),
           py::arg("keys_only") = false, py::arg("beta_threshold") = 0.5,
           py::arg("allow_missing") = true, py::arg("previous_keys") = py::none(),
           py::arg("locality") = false,
           "curve-file JSON text -> dict(curves=JSON text, keys, key_frames, seconds)");
  sub.def(
      "bvh_joint_positions",
      [](const std::string& path) {
        auto clip = rig::clip_from_bvh(io::read_bvh(path), path);
        return py::make_tuple(rig::joint_positions(clip), clip.skeleton->joint_names);
      },
      py::arg("path"),
      "global joint positions [N, J, 3] (aislib's FK, file units) and the joint names");
}

}  // namespace aislib::bindings

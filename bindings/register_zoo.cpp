// aislib.zoo: trained models by name (docs/models.md, "Model zoo"), for notebooks and the
// Blender add-on. Every model is verified against the index's sha256 before it is loaded.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>

#include "aislib/infer/inbetween.h"
#include "aislib/io/curves.h"
#include "aislib/rig/clip.h"
#include "aislib/zoo/zoo.h"
#include "register.h"

namespace py = pybind11;

namespace aislib::bindings {
namespace {

py::dict entry_dict(const zoo::Entry& e) {
  py::dict d;
  d["name"] = e.name;
  d["description"] = e.description;
  d["path"] = e.path();
  d["folder"] = e.folder;
  d["sha256"] = e.sha256;
  d["bytes"] = e.bytes;
  d["rig"] =
      py::dict(py::arg("schema_hash") = e.rig.schema_hash,
               py::arg("controllers") = e.rig.controllers, py::arg("pose_dim") = e.rig.pose_dim);
  d["data"] = e.data;
  d["licence"] = e.licence;
  d["trained"] =
      py::dict(py::arg("command") = e.trained_command, py::arg("revision") = e.trained_revision);
  d["held_out"] = e.held_out;
  d["scores"] = e.scores;
  d["score_command"] = e.score_command;
  d["prepare_command"] = e.prepare_command;
  return d;
}

py::list entries(const std::vector<zoo::Entry>& v) {
  py::list out;
  for (const auto& e : v) out.append(entry_dict(e));
  return out;
}

/// The zoo models whose rig has every one of `controllers` (zoo::rig_covers).
py::list covering(const std::vector<std::string>& controllers) {
  std::vector<zoo::Entry> out;
  for (const auto& e : zoo::list()) {
    if (zoo::rig_covers(zoo::entry_schema(e), controllers)) out.push_back(e);
  }
  return entries(out);
}

}  // namespace

void register_zoo(py::module_& m) {
  auto sub = m.def_submodule(
      "zoo",
      "Trained models by name: the user zoo ($AISLIB_MODELS or ~/.local/share/aislib/models) "
      "before the shipped one (models/ of the source tree). zoo:NAME works wherever a checkpoint "
      "path does.");
  sub.def(
      "list", [] { return entries(zoo::list()); },
      "Every zoo model as a dict (name, description, path, sha256, bytes, rig {schema_hash, "
      "controllers, pose_dim}, data, licence, trained {command, revision}, held_out, scores, "
      "score_command); a user model hides a shipped one of the same name.");
  sub.def(
      "find", [](const std::string& name) { return entry_dict(zoo::find(name)); }, py::arg("name"),
      "One model's dict; an unknown name raises UsageError listing the known.");
  sub.def("resolve", &zoo::resolve, py::arg("spec"),
          "zoo:NAME -> the verified checkpoint path (CheckpointError when its sha256 differs from "
          "the index's); any other string unchanged.");
  sub.def(
      "load",
      [](const std::string& name, std::optional<int64_t> window) {
        const std::string spec = zoo::zoo_name(name) ? name : "zoo:" + name;
        py::gil_scoped_release release;
        const auto path = zoo::resolve(spec);
        infer::Inbetweener model(path);
        model.set_window(window ? *window : infer::run_training_window(path));
        return model;
      },
      py::arg("name"), py::arg("window") = py::none(),
      "An aislib.infer.Inbetweener of the zoo model NAME (or 'zoo:NAME'), verified first; its "
      "window is the model's training window unless given (0: the whole keypose span).");
  sub.def("matching", &covering, py::arg("controllers"),
          "The zoo models whose rig has every one of these controllers (those an action animates): "
          "the models that can in-between it.");
  sub.def(
      "matching_curves",
      [](const std::string& curves_json) {
        const auto clip = rig::clip_from_curves(io::parse_curves(curves_json, "<curves>"));
        std::vector<std::string> names;
        for (const auto& c : clip.schema.controllers()) names.push_back(c.name);
        return covering(names);
      },
      py::arg("curves"),
      "matching() for the controllers a curve file's JSON text (an action exported as "
      "*.keys.json) animates, as aislib reads them.");
  sub.def(
      "register",
      [](const std::string& checkpoint, const std::string& name, const std::string& licence,
         const std::string& folder, const std::string& description, const std::string& data,
         const std::string& held_out, const std::string& trained_command, bool replace) {
        zoo::RegisterOptions o;
        o.name = name;
        o.licence = licence;
        o.folder = folder;
        o.description = description;
        o.data = data;
        o.held_out = held_out;
        o.trained_command = trained_command;
        o.replace = replace;
        return entry_dict(zoo::register_model(checkpoint, o));
      },
      py::arg("checkpoint"), py::arg("name"), py::arg("licence"), py::arg("folder") = "",
      py::arg("description") = "", py::arg("data") = "", py::arg("held_out") = "",
      py::arg("trained_command") = "", py::arg("replace") = false,
      "Copies a trained checkpoint (with its run's config.json and meta.json) into a zoo folder "
      "(default: the user zoo) and indexes it; returns its dict.");
  sub.def("user_dir", &zoo::user_dir, "The user zoo folder (it may not exist yet).");
  sub.def("shipped_dir", &zoo::shipped_dir, "The shipped zoo folder (models/ of the source tree).");
}

}  // namespace aislib::bindings

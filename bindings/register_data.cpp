// aislib.data: loading clips, windows and splits; the production-style synthetic generator.
#include "aislib/data/dataset.h"
#include "aislib/data/synthetic.h"
#include "common.h"
#include "register.h"

namespace aislib::bindings {
namespace {

namespace data = aislib::data;

/// SyntheticOptions from keyword arguments; `style` is a preset name or a dict of style fields.
data::SyntheticOptions synthetic_options(const py::kwargs& kwargs) {
  nlohmann::json j = nlohmann::json::object();
  data::SyntheticStyle style;
  for (auto item : kwargs) {
    const std::string key = py::str(item.first);
    if (key == "style") {
      if (py::isinstance<py::str>(item.second)) {
        style = data::SyntheticStyle::preset(py::str(item.second));
      } else if (py::isinstance<data::SyntheticStyle>(item.second)) {
        style = item.second.cast<data::SyntheticStyle>();
      } else {
        style = data::SyntheticStyle::from_json(from_python(item.second));
      }
      continue;
    }
    j[key] = from_python(item.second);
  }
  const auto known = data::SyntheticOptions().to_json();
  for (const auto& [k, v] : j.items()) {
    if (!known.contains(k)) {
      std::string names;
      for (const auto& [n, _] : known.items()) names += (names.empty() ? "" : ", ") + n;
      raise(PyExc_TypeError,
            "SyntheticOptions: unknown argument '" + k + "' (known: " + names + ")");
    }
  }
  data::SyntheticOptions o;
  try {
    o = data::SyntheticOptions::from_json(j);
  } catch (const nlohmann::json::exception& e) {
    raise(PyExc_TypeError, std::string("SyntheticOptions: ") + e.what());
  }
  o.style = style;
  o.validate();
  return o;
}

}  // namespace

void register_data(py::module_& root) {
  auto m = root.def_submodule("data", "Clip loading, windows, splits, the synthetic generator.");

  m.def(
      "load_clips",
      [](const std::vector<std::string>& paths, const std::string& prefer, int num_threads) {
        data::LoadOptions o;
        o.prefer = prefer;
        o.num_threads = num_threads;
        return data::load_clips(paths, o);
      },
      py::arg("paths"), py::arg("prefer") = "auto", py::arg("num_threads") = 0,
      py::call_guard<py::gil_scoped_release>(),
      "Loads every clip (*.bvh, *.keys.json) of files, folders (recursive) or globs, sorted by "
      "path. prefer: auto | bvh | curves for folders holding both.");
  m.def(
      "find_clip_files",
      [](const std::vector<std::string>& paths, const std::string& prefer) {
        data::LoadOptions o;
        o.prefer = prefer;
        return data::find_clip_files(paths, o);
      },
      py::arg("paths"), py::arg("prefer") = "auto");
  m.def("load_clip", &data::load_clip, py::arg("path"), py::call_guard<py::gil_scoped_release>());

  py::class_<data::Window>(m, "Window")
      .def_readonly("clip", &data::Window::clip)
      .def_readonly("start", &data::Window::start)
      .def_readonly("length", &data::Window::length)
      .def("__repr__", [](const data::Window& w) {
        return "Window(clip=" + std::to_string(w.clip) + ", start=" + std::to_string(w.start) +
               ", length=" + std::to_string(w.length) + ")";
      });
  m.def("make_windows", &data::make_windows, py::arg("clips"), py::arg("length"), py::arg("stride"),
        py::arg("strict_end") = false,
        "Windows of `length` frames every `stride` frames (start + length <= N; < N with "
        "strict_end, as LaFAN1).");
  py::class_<data::Split>(m, "Split")
      .def_readonly("train", &data::Split::train)
      .def_readonly("test", &data::Split::test);
  m.def("split_by_pattern", &data::split_by_pattern, py::arg("clips"), py::arg("test_pattern"));
  m.def("split_by_fraction", &data::split_by_fraction, py::arg("clips"), py::arg("test_fraction"),
        py::arg("seed"),
        "Deterministic split by clip (hash of seed and name), as the trainer and ais eval.");

  py::class_<data::SyntheticStyle>(m, "SyntheticStyle",
                                   "How a synthetic character is animated (docs/synthetic.md).")
      .def(py::init<>())
      .def_static("preset", &data::SyntheticStyle::preset, py::arg("name"),
                  "'studio' (the defaults) or 'snappy'.")
      .def_static("preset_names", &data::SyntheticStyle::preset_names)
      .def("to_json", [](const data::SyntheticStyle& s) { return to_python(s.to_json()); })
      .def_static(
          "from_json",
          [](const py::object& j) { return data::SyntheticStyle::from_json(from_python(j)); },
          py::arg("json"));

  py::class_<data::SyntheticOptions>(m, "SyntheticOptions")
      .def(py::init([](const py::kwargs& kw) { return synthetic_options(kw); }),
           "Keyword arguments: pose_dim (D, >= 45), fps, min_frames, max_frames, library_size, "
           "character_seed, name_prefix, style (a preset name, a SyntheticStyle or a dict).")
      .def_readwrite("pose_dim", &data::SyntheticOptions::pose_dim)
      .def_readwrite("fps", &data::SyntheticOptions::fps)
      .def_readwrite("min_frames", &data::SyntheticOptions::min_frames)
      .def_readwrite("max_frames", &data::SyntheticOptions::max_frames)
      .def_readwrite("library_size", &data::SyntheticOptions::library_size)
      .def_readwrite("character_seed", &data::SyntheticOptions::character_seed)
      .def_readwrite("name_prefix", &data::SyntheticOptions::name_prefix)
      .def_readwrite("style", &data::SyntheticOptions::style)
      .def("to_json", [](const data::SyntheticOptions& o) { return to_python(o.to_json()); });

  py::class_<data::SyntheticClip>(m, "SyntheticClip")
      .def_readonly("clip", &data::SyntheticClip::clip, "the dense clip (production_keys = block)")
      .def_readonly("curves", &data::SyntheticClip::curves, "block and in-between keys as F-curves")
      .def_readonly("block_keys", &data::SyntheticClip::block_keys)
      .def_readonly("breakdown_keys", &data::SyntheticClip::breakdown_keys)
      .def_readonly("all_keys", &data::SyntheticClip::all_keys);

  py::class_<data::SyntheticCharacter>(m, "SyntheticCharacter",
                                       "A production-style character: its rig and pose library.")
      .def(py::init([](const py::kwargs& kw) {
             return data::SyntheticCharacter(synthetic_options(kw));
           }),
           "Keyword arguments as SyntheticOptions (e.g. pose_dim=64, character_seed=1).")
      .def(py::init<data::SyntheticOptions>(), py::arg("options"))
      .def_property_readonly("options", &data::SyntheticCharacter::options)
      .def_property_readonly("schema", &data::SyntheticCharacter::schema)
      .def_property_readonly("root_controller", &data::SyntheticCharacter::root_controller)
      .def("generate_clip", &data::SyntheticCharacter::generate_clip, py::arg("name"),
           py::arg("seed"), py::arg("target_frames") = 0, py::call_guard<py::gil_scoped_release>(),
           "One clip; the same (seed, target_frames) gives the same clip.")
      .def("generate", &data::SyntheticCharacter::generate, py::arg("hours"), py::arg("seed"),
           py::arg("num_threads") = 0, py::call_guard<py::gil_scoped_release>(),
           "Clips until their lengths add up to `hours` of animation.");

  m.def(
      "write_synthetic_dataset",
      [](const std::string& dir, const std::vector<data::SyntheticClip>& clips,
         const data::SyntheticOptions& options, uint64_t seed, int num_threads) {
        py::gil_scoped_release release;
        data::write_synthetic_dataset(dir, clips, options, seed, num_threads);
      },
      py::arg("dir"), py::arg("clips"), py::arg("options"), py::arg("seed"),
      py::arg("num_threads") = 0,
      "DIR/<clip>.keys.json per clip and DIR/synthetic.json (options, seed, rig, true block "
      "keys), readable by read_synthetic_dataset and `ais eval --data DIR`.");
  py::class_<data::SyntheticDataset>(m, "SyntheticDataset")
      .def_readonly("options", &data::SyntheticDataset::options)
      .def_readonly("seed", &data::SyntheticDataset::seed)
      .def_readonly("schema", &data::SyntheticDataset::schema)
      .def_readonly("clips", &data::SyntheticDataset::clips)
      .def_readonly("all_keys", &data::SyntheticDataset::all_keys);
  m.def("read_synthetic_dataset", &data::read_synthetic_dataset, py::arg("dir"),
        py::arg("num_threads") = 0, py::call_guard<py::gil_scoped_release>());
}

}  // namespace aislib::bindings

// aislib.schedules: keypose schedules by name (the CLI's registry and YAML keys), the schedule
// functions, augmentation and the paper's evaluation sets.
#include "aislib/config/reader.h"
#include "aislib/rig/clip.h"
#include "aislib/schedules/augmentation.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/schedules/lafan1.h"
#include "aislib/schedules/production.h"
#include "aislib/schedules/random.h"
#include "aislib/schedules/registry.h"
#include "aislib/schedules/uniform.h"
#include "aislib/train/config.h"
#include "common.h"
#include "register.h"

namespace aislib::bindings {
namespace {

namespace sch = aislib::schedules;

/// An RNG argument: an aislib.schedules.Rng (advanced in place), an int seed, or None (seed 0).
struct RngArg {
  sch::Rng local;
  sch::Rng* rng = &local;
};

void rng_from(const py::object& obj, RngArg& out) {
  if (obj.is_none()) {
    out.local.seed(0);
  } else if (py::isinstance<sch::Rng>(obj)) {
    out.rng = obj.cast<sch::Rng*>();
  } else if (py::isinstance<py::int_>(obj)) {
    if (obj.cast<py::int_>() < py::int_(0)) {
      raise(PyExc_ValueError, "argument 'rng': a seed must be a non-negative integer");
    }
    out.local.seed(obj.cast<uint64_t>());
  } else {
    raise(PyExc_TypeError, "argument 'rng': expected an aislib.schedules.Rng, an int seed or None");
  }
}

/// ScheduleOptions through the YAML reader of the `schedule` section (same keys, same checks).
sch::ScheduleOptions schedule_options(const std::string& name, int level, const py::dict& kwargs) {
  nlohmann::json j = from_python(kwargs);
  j["name"] = name;
  if (level != 0 || !j.contains("augmentation")) j["augmentation"] = level;
  auto doc = config::Document::from_string(nlohmann::json{{"schedule", j}}.dump(), "schedule");
  config::Diagnostics diag;
  auto root = doc.root(diag);
  auto options = train::read_schedule_options(root.section("schedule"));
  diag.throw_if_any("schedule");
  return options;
}

/// ScheduleInput from the select() arguments; pose/features are checked as [N, F] float.
sch::ScheduleInput schedule_input(const std::optional<at::Tensor>& pose,
                                  const std::optional<at::Tensor>& features, const rig::Clip* clip,
                                  int64_t frames) {
  sch::ScheduleInput in;
  ShapeCheck check;
  if (pose) in.pose = check(*pose, "pose", {"N", "D"}, DtypeKind::kFloat);
  if (features) in.features = check(*features, "features", {"N", "F"}, DtypeKind::kFloat);
  in.clip = clip;
  in.frames = frames;
  if (!pose && !features && !clip && frames <= 0) {
    raise(PyExc_ValueError, "give pose [N, D], features [N, F], clip or frames");
  }
  return in;
}

sch::DbaOptions dba_options(const py::kwargs& kwargs) {
  py::dict d;
  d["dba"] = kwargs;
  return schedule_options("dba", 0, d).dba;
}

}  // namespace

void register_schedules(py::module_& root) {
  auto m = root.def_submodule(
      "schedules", "Keypose schedules: a dense sequence -> input keypose indices {0, ..., N-1}.");

  py::class_<sch::Rng>(m, "Rng", "The schedules' RNG (std::mt19937_64), same on every platform.")
      .def(py::init<uint64_t>(), py::arg("seed") = 0)
      .def(
          "seed", [](sch::Rng& r, uint64_t s) { r.seed(s); }, py::arg("seed"));
  m.def("derive_seed", &sch::derive_seed, py::arg("seed"), py::arg("index"));

  py::class_<PySchedule>(m, "Schedule", "A keypose schedule built by name (aislib.schedules.get).")
      .def_property_readonly("name", [](const PySchedule& s) { return s.ptr->name(); })
      .def("describe", [](const PySchedule& s) { return s.ptr->describe(); })
      .def_property_readonly("deterministic",
                             [](const PySchedule& s) { return s.ptr->deterministic(); })
      .def(
          "select",
          [](const PySchedule& s, std::optional<at::Tensor> pose,
             std::optional<at::Tensor> features, const rig::Clip* clip, int64_t frames,
             const py::object& rng) {
            auto in = schedule_input(pose, features, clip, frames);
            RngArg r;
            rng_from(rng, r);
            py::gil_scoped_release release;
            return s.ptr->select(in, *r.rng);
          },
          py::arg("pose") = py::none(), py::kw_only(), py::arg("features") = py::none(),
          py::arg("clip") = nullptr, py::arg("frames") = 0, py::arg("rng") = py::none(),
          "Sorted keypose indices with 0 and N-1. pose [N, D] (DBA measures speed on it: pass a "
          "normalised, root-relative pose, see schedule_input), or features [N, F], or a clip (for "
          "`production`), or frames (N alone, for random/uniform/lafan1). rng: Rng (advanced), "
          "int seed, or None (seed 0).")
      .def("__repr__", [](const PySchedule& s) { return "Schedule(" + s.ptr->describe() + ")"; });

  m.def(
      "get",
      [](const std::string& name, int level, const py::kwargs& kwargs) {
        return PySchedule{sch::make_schedule(schedule_options(name, level, kwargs))};
      },
      py::arg("name"), py::arg("level") = 0,
      "A schedule by name (dba | random | random_gap | uniform | lafan1 | transition | "
      "production), through the same "
      "registry and YAML keys as the CLI. level 1-3: the paper's augmentation on top (level=0: "
      "none). Keyword options as in the `schedule` YAML section: ratio, interval, lafan1_gap, "
      "lafan1_context, transition={context, min_gap, max_gap, weighting}, random_gap={probability, "
      "min_gap, max_gap, weighting}, dba={sigma0, num_scales, min_scales, rest_threshold, track_radius, "
      "min_gap}. aislib.ConfigError on a bad name or value.");
  m.def("names", &sch::schedule_names, "The registered schedule names.");

  m.def(
      "dba_keyposes",
      [](const at::Tensor& x, const py::kwargs& kwargs) {
        ShapeCheck check;
        check(x, "x", {"N", "F"}, DtypeKind::kFloat);
        auto o = dba_options(kwargs);
        py::gil_scoped_release release;
        return sch::dba_keyposes(x, o);
      },
      py::arg("x"),
      "DBA keyposes of x [N, F] (local minima of motion speed across scales). Keyword options: "
      "sigma0, num_scales, min_scales, rest_threshold, track_radius, min_gap.");
  m.def(
      "dba_speeds",
      [](const at::Tensor& x) {
        ShapeCheck check;
        check(x, "x", {"N", "F"}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return sch::dba_speeds(x);
      },
      py::arg("x"), "[2, N] float64: motion speed s_t and rest speed r_t of x [N, F].");
  m.def(
      "random_keys",
      [](int64_t n, double ratio, const py::object& rng) {
        RngArg r;
        rng_from(rng, r);
        return sch::random_keys(n, ratio, *r.rng);
      },
      py::arg("num_frames"), py::arg("ratio"), py::arg("rng") = py::none(),
      "K = max(2, round((1 - r) N)) keyposes with 0 and N-1.");
  m.def("uniform_keys", &sch::uniform_keys, py::arg("num_frames"), py::arg("interval"));
  m.def("lafan1_keys", &sch::lafan1_keys, py::arg("num_frames"), py::arg("gap") = -1,
        py::arg("context") = 10, "{0..C-1} ∪ {C+n..N-1} (the LaFAN1 protocol).");
  m.def("production_keys", &sch::production_keys, py::arg("clip"));
  m.def(
      "augment_keys",
      [](const std::vector<int64_t>& keys, int64_t n, int level, const py::object& rng) {
        RngArg r;
        rng_from(rng, r);
        return sch::augment_keys(keys, n, sch::AugmentationParams::level(level), *r.rng);
      },
      py::arg("keys"), py::arg("num_frames"), py::arg("level"), py::arg("rng") = py::none(),
      "The paper's augmentation (level 1-3: removal, addition, global shift, jitter).");
  m.def("finalize_keys", &sch::finalize_keys, py::arg("keys"), py::arg("num_frames"));

  py::class_<sch::KeyMatch>(m, "KeyMatch")
      .def_readonly("predicted", &sch::KeyMatch::predicted)
      .def_readonly("reference", &sch::KeyMatch::reference)
      .def_readonly("matched", &sch::KeyMatch::matched)
      .def("precision", &sch::KeyMatch::precision)
      .def("recall", &sch::KeyMatch::recall);
  m.def("match_keys", &sch::match_keys, py::arg("predicted"), py::arg("reference"),
        py::arg("num_frames"), py::arg("tolerance") = 1, py::arg("exclude_endpoints") = true);

  m.def(
      "schedule_input_pose",
      [](const rig::Clip& clip, const rig::Normalizer* normalizer) {
        auto in = sch::schedule_input(clip, normalizer);
        return in.features.defined() ? in.features : in.pose;
      },
      py::arg("clip"), py::arg("normalizer") = nullptr,
      "What DBA measures speed on for a clip: joint positions [N, 3J] of skeleton clips, else "
      "the root-relative pose [N, D], normalised when a normaliser is given.");

  py::class_<sch::EvalSet>(m, "EvalSet", "The keyposes of every held-out clip under one set.")
      .def_property_readonly("kind", [](const sch::EvalSet& s) { return sch::to_string(s.kind); })
      .def_readonly("schedule", &sch::EvalSet::schedule)
      .def_readonly("clips", &sch::EvalSet::clips)
      .def_readonly("keys", &sch::EvalSet::keys);
  m.def(
      "make_eval_set",
      [](const std::string& kind, const std::vector<rig::Clip>& clips,
         const std::vector<int>& held_out, const rig::Normalizer* normalizer, double ratio,
         uint64_t seed) {
        sch::EvalSetOptions o;
        o.ratio = ratio;
        o.seed = seed;
        const auto k = sch::parse_eval_set_kind(kind);
        py::gil_scoped_release release;
        return sch::make_eval_set(k, clips, held_out, normalizer, o);
      },
      py::arg("kind"), py::arg("clips"), py::arg("held_out"), py::arg("normalizer") = nullptr,
      py::arg("ratio") = 0.9, py::arg("seed") = 1234,
      "The paper's Algo (DBA), Rand (random r, fixed seed) or Prod (production keys) set of the "
      "held-out clips. seed 1234 is the experiment runner's and ais eval's default.");
}

}  // namespace aislib::bindings

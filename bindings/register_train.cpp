// aislib.train: run configs, training data and batches, the loss, the C++ trainer and the
// experiment runner, with a Python callback per logged step; the `tune:` block of an experiment
// (the search itself is python/aislib/tune.py, on Optuna).

#include <filesystem>

#include "aislib/config/reader.h"
#include "aislib/train/config.h"
#include "aislib/train/experiment.h"
#include "aislib/train/loss.h"
#include "aislib/train/pipeline.h"
#include "aislib/train/trainer.h"
#include "aislib/train/tune.h"
#include "common.h"
#include "py_model.h"
#include "register.h"

namespace aislib::bindings {
namespace {

namespace tr = aislib::train;

/// A Python callable called from C++ (the GIL is taken for the call). A Python exception raised
/// by it is kept and re-raised as itself once the C++ call has unwound.
template <typename... Args>
struct Callback {
  std::shared_ptr<py::function> fn;
  std::shared_ptr<std::exception_ptr> error = std::make_shared<std::exception_ptr>();

  explicit Callback(const py::object& f) {
    if (f.is_none()) return;
    if (!PyCallable_Check(f.ptr()))
      raise(PyExc_TypeError, "argument 'on_log': expected a callable");
    fn = std::shared_ptr<py::function>(new py::function(py::reinterpret_borrow<py::function>(f)),
                                       [](py::function* p) {
                                         py::gil_scoped_acquire gil;
                                         delete p;
                                       });
  }
  void operator()(const Args&... args, const nlohmann::json& record) const {
    py::gil_scoped_acquire gil;
    try {
      (*fn)(args..., to_python(record));
    } catch (py::error_already_set&) {
      *error = std::current_exception();
      throw std::runtime_error("the on_log callback raised");
    }
  }
  /// Re-raises the callback's exception, if any (call with the GIL held).
  void rethrow() const {
    if (*error) std::rethrow_exception(*error);
  }
};

tr::RunConfig run_config_from(const py::object& cfg, const py::object& overrides) {
  const auto ov = overrides_from_python(overrides);
  if (py::isinstance<tr::RunConfig>(cfg)) {
    if (!ov.empty()) {
      auto doc =
          config::Document::from_string(tr::to_json(cfg.cast<tr::RunConfig>()).dump(), "<config>");
      for (const auto& o : ov) doc.set(o);
      return tr::read_run_config(doc);
    }
    return cfg.cast<tr::RunConfig>();
  }
  if (py::isinstance<py::str>(cfg) ||
      py::isinstance(cfg, py::module_::import("os").attr("PathLike"))) {
    const std::string s = py::str(py::module_::import("os").attr("fspath")(cfg));
    std::error_code ec;
    if (s.find('\n') == std::string::npos && std::filesystem::is_regular_file(s, ec)) {
      return tr::load_run_config(s, ov);
    }
    auto doc = config::Document::from_string(s, "<yaml>");
    for (const auto& o : ov) doc.set(o);
    return tr::read_run_config(doc);
  }
  if (!py::isinstance<py::dict>(cfg)) {
    raise(PyExc_TypeError,
          "argument 'config': expected a RunConfig, a dict, a YAML string or a YAML file path");
  }
  auto doc = config::Document::from_string(from_python(cfg).dump(), "<dict>");
  for (const auto& o : ov) doc.set(o);
  return tr::read_run_config(doc);
}

py::dict train_result(const tr::TrainResult& r) {
  py::dict d;
  d["step"] = r.step;
  d["best_val_stl1"] = r.best_val_stl1;
  d["best_checkpoint"] = r.best_checkpoint;
  d["last_checkpoint"] = r.last_checkpoint;
  d["finished"] = r.finished;
  d["stopped_early"] = r.stopped_early;
  d["interrupted"] = r.interrupted;
  d["data_wait_fraction"] = r.data_wait_fraction;
  d["windows_per_second"] = r.windows_per_second;
  return d;
}

py::dict experiment_result(const tr::ExperimentResult& r) {
  py::dict scores;
  for (const auto& [row, sets] : r.scores) {
    py::dict per_set;
    for (const auto& [set, list] : sets) {
      py::list seeds;
      for (const auto& s : list) {
        py::dict d;
        d["stl1"] = s.stl1;
        d["npss"] = s.npss;
        d["l1"] = s.l1;
        seeds.append(d);
      }
      per_set[py::str(set)] = seeds;
    }
    scores[py::str(row)] = per_set;
  }
  py::dict lafan1;
  for (const auto& [row, gaps] : r.lafan1) {
    py::dict per_gap;
    for (const auto& [gap, list] : gaps) {
      py::list seeds;
      for (const auto& v : list) {
        py::dict d;
        d["l2p"] = v[0];
        d["l2q"] = v[1];
        d["npss"] = v[2];
        seeds.append(d);
      }
      per_gap[py::int_(gap)] = seeds;
    }
    lafan1[py::str(row)] = per_gap;
  }
  py::dict d;
  d["rows"] = r.rows;
  d["sets"] = r.sets;
  d["scores"] = scores;
  d["lafan1"] = lafan1;
  d["lafan1_windows"] = r.lafan1_windows;
  d["markdown"] = r.markdown;
  d["csv"] = r.csv;
  return d;
}

const tr::TuneStudy& study_of(const tr::TuneSpec& spec, const std::string& variant) {
  for (const auto& s : spec.studies) {
    if (s.variant == variant) return s;
  }
  std::string known;
  for (const auto& s : spec.studies) known += (known.empty() ? "" : ", ") + s.variant;
  raise(PyExc_ValueError, "argument 'variant': '" + variant + "' is not tuned (tuned: " + known + ")");
}

/// The loss module with its sigma exposed as a torch.nn.Parameter.
struct PyLoss {
  tr::PoseLoss loss{nullptr};
};

}  // namespace

void register_train(py::module_& root) {
  auto m = root.def_submodule(
      "train", "Run configs, training data and batches, the loss, the trainer, experiments.");

  py::class_<tr::RunConfig>(m, "RunConfig",
                            "A validated run config (data, model, schedule, "
                            "train, eval sections).")
      .def_readwrite("name", &tr::RunConfig::name)
      .def(
          "to_json", [](const tr::RunConfig& c) { return to_python(tr::to_json(c)); },
          "Every field as a dict (what the run directory's config.json holds).")
      .def("__repr__", [](const tr::RunConfig& c) { return "RunConfig('" + c.name + "')"; });
  m.def("run_config", &run_config_from, py::arg("config"), py::arg("overrides") = py::none(),
        "A RunConfig from a YAML file path (with `defaults:` includes), a YAML string or a dict, "
        "after 'a.b=value' overrides (dict {'train.steps': 100} or list). aislib.ConfigError "
        "lists every problem.");

  m.def(
      "experiment_runs",
      [](const std::string& path, const py::object& overrides) {
        const auto spec = tr::read_experiment(path, overrides_from_python(overrides));
        py::list runs;
        for (const auto& [variant, config] : spec.runs) runs.append(py::make_tuple(variant, config));
        return runs;
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "The runs of an experiment file as `ais run` expands them: [(variant, RunConfig)] in order, one "
      "per variant and seed, after overrides ('scale=medium', 'experiment.seeds=[0,1]', "
      "'train.steps=50'). Every run's config is validated (aislib.ConfigError lists every problem).");

  py::class_<tr::TuneParam>(m, "TuneParam", "One dimension of a search space (tune.space).")
      .def_readonly("key", &tr::TuneParam::key, "the run config key, e.g. train.optim.lr")
      .def_readonly("type", &tr::TuneParam::type, "float | int | categorical")
      .def_readonly("low", &tr::TuneParam::low)
      .def_readonly("high", &tr::TuneParam::high)
      .def_readonly("log", &tr::TuneParam::log)
      .def_readonly("step", &tr::TuneParam::step, "0: no grid (float) / 1 (int)")
      .def_readonly("choices", &tr::TuneParam::choices, "categorical: each choice as YAML text")
      .def("__repr__", [](const tr::TuneParam& p) { return "TuneParam('" + p.key + "', " + p.type + ")"; });
  py::class_<tr::TuneStudy>(m, "TuneStudy", "The search over one variant of the experiment.")
      .def_readonly("variant", &tr::TuneStudy::variant)
      .def_readonly("overrides", &tr::TuneStudy::overrides, "the variant's own overrides")
      .def_readonly("space", &tr::TuneStudy::space);
  py::class_<tr::TuneSpec>(m, "TuneSpec", "An experiment file's validated `tune:` block (docs/tuning.md).")
      .def_property_readonly("name", [](const tr::TuneSpec& s) { return s.experiment.name; })
      .def_property_readonly("scale", [](const tr::TuneSpec& s) { return s.experiment.scale; })
      .def_property_readonly("source", [](const tr::TuneSpec& s) { return s.experiment.source; })
      .def_readonly("trials", &tr::TuneSpec::trials)
      .def_readonly("seed", &tr::TuneSpec::seed, "train.seed of every trial")
      .def_readonly("metric", &tr::TuneSpec::metric)
      .def_readonly("direction", &tr::TuneSpec::direction)
      .def_readonly("sampler", &tr::TuneSpec::sampler)
      .def_readonly("sampler_seed", &tr::TuneSpec::sampler_seed)
      .def_readonly("sampler_startup_trials", &tr::TuneSpec::sampler_startup_trials)
      .def_readonly("pruner", &tr::TuneSpec::pruner)
      .def_readonly("pruner_startup_trials", &tr::TuneSpec::pruner_startup_trials)
      .def_readonly("pruner_warmup_steps", &tr::TuneSpec::pruner_warmup_steps)
      .def_readonly("studies", &tr::TuneSpec::studies)
      .def(
          "trial_overrides",
          [](const tr::TuneSpec& s, const std::string& variant, const std::vector<std::string>& params) {
            return tr::tune_trial_overrides(s, study_of(s, variant), params);
          },
          py::arg("variant"), py::arg("params"),
          "The overrides of a trial after the experiment's base ones (what best.yaml lists for "
          "the variant): the command line's, the variant's, train.val_metric, then params "
          "['key=value', ...].")
      .def(
          "trial_config",
          [](const tr::TuneSpec& s, const std::string& variant, const std::vector<std::string>& params,
             const std::string& name) { return tr::tune_trial_config(s, study_of(s, variant), params, name); },
          py::arg("variant"), py::arg("params"), py::arg("name"),
          "The validated RunConfig of a trial (train.seed = seed), named `name`.");
  m.def(
      "read_tune",
      [](const std::string& path, const py::object& overrides) {
        return tr::read_tune(path, overrides_from_python(overrides));
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "An experiment file's `tune:` block, validated with every problem at once "
      "(aislib.ConfigError): overrides as for experiment_runs, plus 'tune.a.b=value' and "
      "override files (best.yaml).");

  py::class_<tr::PreparedData>(m, "PreparedData",
                               "Clips with one rig, a normaliser fitted on the training clips "
                               "and the train/val/test split (clip indices).")
      .def_readonly("schema", &tr::PreparedData::schema)
      .def_readonly("normalizer", &tr::PreparedData::normalizer)
      .def_readonly("clips", &tr::PreparedData::clips)
      .def_readonly("train", &tr::PreparedData::train)
      .def_readonly("val", &tr::PreparedData::val)
      .def_readonly("test", &tr::PreparedData::test)
      .def_readonly("facing_frame", &tr::PreparedData::facing_frame,
                    "window frame at which windows are turned to face +X (-1: not turned)")
      .def_readonly("skipped_files", &tr::PreparedData::skipped_files,
                    "'file:line: cause' of each file data.on_bad_file: skip left out");
  m.def(
      "load_training_data",
      [](const py::object& cfg) {
        auto c = run_config_from(cfg, py::none());
        py::gil_scoped_release release;
        return tr::load_training_data(c);
      },
      py::arg("config"),
      "The data a run config names (generated or files), split and normalised as the trainer "
      "does.");
  m.def(
      "prepare_data",
      [](std::vector<rig::Clip> clips, double test_fraction, const std::string& test_pattern,
         double val_fraction, uint64_t split_seed, int64_t window, const std::string& val_group) {
        py::gil_scoped_release release;
        return tr::prepare_data(std::move(clips), test_fraction, test_pattern, val_fraction,
                                split_seed, window, val_group);
      },
      py::arg("clips"), py::arg("test_fraction") = 0.05, py::arg("test_pattern") = "",
      py::arg("val_fraction") = 0.05, py::arg("split_seed") = 0, py::arg("window") = 64,
      py::arg("val_group") = "",
      "Splits clips (test by test_pattern or test_fraction, then validation: val_fraction of the "
      "training clips, or of their groups under the regex val_group) and fits the normaliser.");
  m.def(
      "window_pose",
      [](const tr::PreparedData& d, int clip, int64_t start, int64_t length) {
        return tr::window_pose(d, clip, start, length);
      },
      py::arg("data"), py::arg("clip"), py::arg("start"), py::arg("length"),
      "Frames [start, start+length) of a clip, root-relative, turned to face +X at "
      "data.facing_frame when it is set, and normalised: [length, D].");
  m.def(
      "set_facing_frame",
      [](tr::PreparedData& d, int64_t frame, int64_t window) {
        py::gil_scoped_release release;
        tr::set_facing_frame(d, frame, window);
      },
      py::arg("data"), py::arg("frame"), py::arg("window") = 64,
      "Turn every window the data gives to face +X at `frame` (-1: off), as the LaFAN1 benchmark "
      "prepares its windows (data.facing_frame), and refit the normaliser on the turned "
      "training windows of `window` frames.");

  py::class_<tr::Batch>(m, "Batch", "A training batch: the masked input and the ground truth.")
      .def_readonly("step", &tr::Batch::step)
      .def_readonly("masked", &tr::Batch::masked)
      .def_readonly("target", &tr::Batch::target, "[B, N, D] normalised ground truth")
      .def_readonly("clips", &tr::Batch::clips)
      .def_readonly("starts", &tr::Batch::starts);
  m.def(
      "training_batch",
      [](const tr::PreparedData& d, const PySchedule& schedule, int64_t step, uint64_t seed,
         int64_t batch_size, int64_t window) {
        py::gil_scoped_release release;
        return tr::make_training_batch(d, *schedule.ptr, step, seed, batch_size, window);
      },
      py::arg("data"), py::arg("schedule"), py::arg("step"), py::arg("seed") = 0,
      py::arg("batch_size") = 16, py::arg("window") = 64,
      "Batch `step` as the trainer draws it: windows uniform over the training clips, keyposes "
      "from the schedule, a pure function of (seed, step).");
  m.def(
      "collate",
      [](const std::vector<at::Tensor>& poses, const std::vector<std::vector<int64_t>>& keys) {
        for (size_t i = 0; i < poses.size(); ++i) {
          ShapeCheck check;  // lengths differ between sequences, D does not
          if (i > 0) check.bind("D", poses[0].size(1), "D of poses[0]");
          check(poses[i], "poses[" + std::to_string(i) + "]", {"L", "D"}, DtypeKind::kFloat32);
        }
        if (keys.size() != poses.size()) {
          raise(PyExc_ValueError, "argument 'keys': expected one index list per pose sequence (" +
                                      std::to_string(poses.size()) + "), got " +
                                      std::to_string(keys.size()));
        }
        py::gil_scoped_release release;
        return tr::collate(poses, keys);
      },
      py::arg("poses"), py::arg("keys"),
      "Pads [L_b, D] sequences and their keyposes into a Batch.");

  py::class_<PyLoss>(m, "PoseLoss",
                     "The paper's loss: L1 with one learnable uncertainty sigma_d per dimension "
                     "(weighting='uncertainty'), or plain L1 ('none'); averaged over every counted "
                     "frame (reduction='frames') or per sequence first ('sequences').")
      .def(py::init([](int64_t pose_dim, const std::string& weighting, const std::string& frames,
                       const std::string& reduction) {
             // std::invalid_argument (an unknown name) reaches Python as ValueError.
             return PyLoss{tr::PoseLoss(tr::pose_loss_options(pose_dim, weighting, frames, reduction))};
           }),
           py::arg("pose_dim"), py::arg("weighting") = "uncertainty", py::arg("frames") = "all",
           py::arg("reduction") = "frames")
      .def(
          "forward",
          [](PyLoss& l, const at::Tensor& pred, const at::Tensor& gt, const at::Tensor& valid,
             const at::Tensor& keymask) {
            ShapeCheck check;
            check.bind("D", l.loss->options.pose_dim(), "D of the loss");
            check(pred, "pred", {"B", "N", "D"}, DtypeKind::kFloat);
            check(gt, "gt", {"B", "N", "D"}, DtypeKind::kFloat);
            check(valid, "valid", {"B", "N"}, DtypeKind::kBool);
            check(keymask, "keymask", {"B", "N"}, DtypeKind::kBool);
            py::gil_scoped_release release;
            return l.loss->forward(pred, gt, valid, keymask);
          },
          py::arg("pred"), py::arg("gt"), py::arg("valid"), py::arg("keymask"),
          "Scalar loss of pred, gt [B, N, D] over the counted frames (valid [B, N] bool, "
          "keymask [B, N] bool).")
      .def("__call__", [](py::object self, py::args args,
                          py::kwargs kwargs) { return self.attr("forward")(*args, **kwargs); })
      .def_property_readonly(
          "sigma",
          [](PyLoss& l) -> py::object {
            if (!l.loss->sigma.defined()) return py::none();
            return as_parameter(l.loss->sigma);
          },
          "sigma [D] as a torch.nn.Parameter (the C++ tensor); None for plain L1. Keep it out of "
          "weight decay.")
      .def("parameters", [](PyLoss& l) {
        py::list out;
        for (const auto& t : l.loss->parameters()) out.append(as_parameter(t));
        return out;
      });

  m.def(
      "train",
      [](const py::object& cfg, std::optional<tr::PreparedData> data, const std::string& run_dir,
         bool resume, bool quiet, const py::object& on_log, int64_t stop_after) {
        auto c = run_config_from(cfg, py::none());
        Callback<> cb(on_log);
        tr::TrainerOptions o;
        o.run_dir = run_dir;
        o.resume = resume;
        o.quiet = quiet;
        o.stop_after = stop_after;
        if (cb.fn) o.on_log = [cb](const nlohmann::json& j) { cb(j); };
        tr::TrainResult r;
        try {
          py::gil_scoped_release release;
          const auto d = data ? std::move(*data) : tr::load_training_data(c);
          r = tr::train(c, d, o);
        } catch (...) {
          cb.rethrow();
          throw;
        }
        return train_result(r);
      },
      py::arg("config"), py::arg("data") = py::none(), py::kw_only(), py::arg("run_dir"),
      py::arg("resume") = false, py::arg("quiet") = true, py::arg("on_log") = py::none(),
      py::arg("stop_after") = 0,
      "Trains with the C++ trainer (as `ais train`): config is a RunConfig, dict, YAML string "
      "or path; data defaults to load_training_data(config). on_log(record: dict) is called for "
      "every record written to run_dir/metrics.jsonl. Returns {step, best_val_stl1, "
      "best_checkpoint, last_checkpoint, finished, ...}; load the model with "
      "aislib.load_checkpoint(result['best_checkpoint']).");

  py::class_<tr::EvalSetData>(m, "EvalSetData",
                              "One evaluation set: whole test clips (root-relative, normalised) "
                              "with their keyposes.")
      .def_readonly("name", &tr::EvalSetData::name)
      .def_readonly("sequences", &tr::EvalSetData::sequences);
  m.def(
      "build_eval_sets",
      [](const py::object& cfg, const tr::PreparedData& d) {
        auto c = run_config_from(cfg, py::none());
        py::gil_scoped_release release;
        return tr::build_eval_sets(c, d);
      },
      py::arg("config"), py::arg("data"),
      "The Algo, Rand and Prod sets of the test clips as the experiment runner builds them.");

  m.def(
      "run_experiment",
      [](const std::string& path, const py::object& overrides, const std::string& runs_dir,
         const std::string& results_dir, bool quiet, const py::object& on_log) {
        const auto override_list = overrides_from_python(overrides);
        const auto spec = tr::read_experiment(path, override_list);
        Callback<std::string> cb(on_log);
        tr::ExperimentOptions o;
        o.runs_dir = runs_dir;
        o.results_dir = results_dir;
        o.quiet = quiet;
        o.command_line = "aislib.run_experiment('" + path + "', overrides=[";
        for (size_t i = 0; i < override_list.size(); ++i) o.command_line += (i ? ", '" : "'") + override_list[i] + "'";
        o.command_line += "])";
        if (cb.fn) {
          o.on_log = [cb](const std::string& run, const nlohmann::json& j) { cb(run, j); };
        }
        tr::ExperimentResult r;
        try {
          py::gil_scoped_release release;
          r = tr::run_experiment(spec, o);
        } catch (...) {
          cb.rethrow();
          throw;
        }
        return experiment_result(r);
      },
      py::arg("path"), py::arg("overrides") = py::none(), py::kw_only(),
      py::arg("runs_dir") = "runs", py::arg("results_dir") = "results", py::arg("quiet") = true,
      py::arg("on_log") = py::none(),
      "Runs an experiment file as `ais run` (runs one after another in this process; finished "
      "runs are skipped): overrides {'scale': 'quick', 'train.steps': 50} or ['train.steps=50']. "
      "on_log(run: str, record: dict) per logged step. Returns {rows, sets, scores[row][set] = "
      "[{stl1, npss, l1} per seed], lafan1, markdown, csv}; also writes results_dir/NAME-SCALE.md/.csv with their provenance.");
}

}  // namespace aislib::bindings

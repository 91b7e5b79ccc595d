// aislib.eval: STL1, NPSS, L2P, L2Q, the classical baselines, the evaluator and the LaFAN1
// protocol, with predictors that are models, baselines, checkpoints or Python callables.
#include <torch/csrc/autograd/grad_mode.h>

#include "aislib/eval/baselines.h"
#include "aislib/eval/evaluator.h"
#include "aislib/eval/lafan1.h"
#include "aislib/eval/metrics.h"
#include "common.h"
#include "py_model.h"
#include "register.h"

namespace aislib::bindings {
namespace {

namespace ev = aislib::eval;

/// Anything that in-betweens a masked batch, with what evaluate() needs to know about it.
struct PyPredictor {
  std::string label;
  ev::EvalSubject subject;  ///< predictor, and schema/normalizer of models and checkpoints
  PyModelPtr model;         ///< set for an aislib Model (switched to eval mode while scoring)
};

/// A Python callable (batch, schema) -> p_pred [B, N, D] as a C++ predictor (takes the GIL).
ev::Predictor python_predictor(py::function fn) {
  auto holder = std::shared_ptr<py::function>(new py::function(std::move(fn)), [](py::function* f) {
    py::gil_scoped_acquire gil;
    delete f;
  });
  return [holder](const rig::MaskedBatch& batch, const rig::RigSchema& schema) {
    py::gil_scoped_acquire gil;
    py::object out = (*holder)(batch, schema);
    at::Tensor t;
    try {
      t = out.cast<at::Tensor>();
    } catch (const py::cast_error&) {
      throw std::invalid_argument(
          "predictor: the Python callable must return a torch.Tensor "
          "p_pred [B, N, D]");
    }
    check_cpu(t, "predictor output");
    return t;
  };
}

PyPredictor make_predictor(const py::object& obj) {
  PyPredictor p;
  if (py::isinstance<PyPredictor>(obj)) return obj.cast<PyPredictor>();
  if (py::isinstance<PyModel>(obj)) {
    p.model = obj.cast<PyModelPtr>();
    p.label = "model";
    auto model = p.model;
    p.subject.predictor = [model](const rig::MaskedBatch& batch, const rig::RigSchema&) {
      torch::NoGradGuard no_grad;
      return model->model->forward(batch).p_pred;
    };
    p.subject.schema = model->schema;
    p.subject.normalizer = model->normalizer;
    p.subject.label = "model";
    return p;
  }
  if (py::isinstance<py::str>(obj)) {
    std::string spec = py::str(obj);
    // A bare baseline name is accepted as well as "baseline:NAME" and checkpoint paths.
    for (const auto& name : ev::baseline_names()) {
      if (spec == name || spec == "step") spec = "baseline:" + spec;
    }
    p.subject = ev::make_subject(spec);
    p.label = p.subject.label;
    return p;
  }
  if (PyCallable_Check(obj.ptr())) {
    p.subject.predictor = python_predictor(py::reinterpret_borrow<py::function>(obj));
    p.label = "python";
    p.subject.label = "python";
    // A callable that declares its rig and normaliser (attributes `schema`, `normalizer`; e.g. a
    // wrapper around a checkpoint's Predictor) is scored as a model: normalised poses of its rig.
    // Without them it gets the evaluator's raw poses, as a baseline does.
    if (py::hasattr(obj, "schema") && !obj.attr("schema").is_none())
      p.subject.schema = obj.attr("schema").cast<rig::RigSchema>();
    if (py::hasattr(obj, "normalizer") && !obj.attr("normalizer").is_none())
      p.subject.normalizer = obj.attr("normalizer").cast<rig::Normalizer>();
    return p;
  }
  raise(PyExc_TypeError,
        "argument 'predictor': expected an aislib Model, a baseline name ('slerp', "
        "'baseline:spline', ...), a checkpoint path, or a callable (batch, schema) -> p_pred");
}

/// Puts a Model in eval mode for the scope, then restores its mode.
struct EvalMode {
  explicit EvalMode(const PyModelPtr& m) : model(m) {
    if (model) {
      was_training = model->model->is_training();
      model->model->eval();
    }
  }
  ~EvalMode() {
    if (model) model->model->train(was_training);
  }
  PyModelPtr model;
  bool was_training = false;
};

py::dict scores_dict(const ev::EvalScores& s, const rig::RigSchema& schema) {
  py::dict d;
  d["stl1"] = s.stl1;
  py::list by_controller;
  for (const auto& c : ev::stl1_by_controller(s, schema)) {
    py::dict row;
    row["controller"] = c.controller;
    row["stl1"] = c.stl1;
    row["share"] = c.share;
    by_controller.append(row);
  }
  d["stl1_by_controller"] = by_controller;
  d["npss"] = s.npss;
  d["l1"] = s.l1;
  d["sequences"] = s.sequences;
  d["frames"] = s.frames;
  d["keyposes"] = s.keyposes;
  return d;
}

/// pred and gt [B, N, D] (float) with optional lengths [B].
void check_pair(ShapeCheck& check, const at::Tensor& pred, const at::Tensor& gt,
                const std::optional<at::Tensor>& lengths, at::Tensor* len) {
  check(pred, "pred", {"B", "N", "D"}, DtypeKind::kFloat);
  check(gt, "gt", {"B", "N", "D"}, DtypeKind::kFloat);
  if (lengths) *len = check(*lengths, "lengths", {"B"}, DtypeKind::kInteger);
}

}  // namespace

void register_eval(py::module_& root) {
  auto m = root.def_submodule("eval", "Metrics, baselines, the evaluator, the LaFAN1 protocol.");

  // --- metrics ---
  m.def(
      "stl1",
      [](const at::Tensor& pred, const at::Tensor& gt, std::optional<at::Tensor> keymask,
         std::optional<at::Tensor> lengths, std::optional<std::vector<std::vector<int64_t>>> keys) {
        ShapeCheck check;
        at::Tensor len;
        check_pair(check, pred, gt, lengths, &len);
        if (keymask && keys) raise(PyExc_ValueError, "give either keymask or keys, not both");
        if (keys) {
          if (static_cast<int64_t>(keys->size()) != pred.size(0)) {
            raise(PyExc_ValueError, "argument 'keys': expected B=" + std::to_string(pred.size(0)) +
                                        " index lists, got " + std::to_string(keys->size()));
          }
          py::gil_scoped_release release;
          return ev::stl1(pred, gt, *keys, len);
        }
        if (!keymask) raise(PyExc_ValueError, "give the keyposes: keymask [B, N] bool or keys");
        auto mask = check(*keymask, "keymask", {"B", "N"}, DtypeKind::kBool);
        py::gil_scoped_release release;
        return ev::stl1(pred, gt, mask, len);
      },
      py::arg("pred"), py::arg("gt"), py::arg("keymask") = py::none(),
      py::arg("lengths") = py::none(), py::kw_only(), py::arg("keys") = py::none(),
      "Shift-Tolerant L1 of every sequence (paper, Metrics): pred, gt [B, N, D]; keymask [B, N] "
      "bool or keys (index lists); lengths [B] (default N). Returns [B]. Frames 0 and "
      "lengths[b]-1 are always keyposes. Pass normalised poses (the paper's convention).");
  m.def(
      "l1",
      [](const at::Tensor& pred, const at::Tensor& gt, std::optional<at::Tensor> lengths) {
        ShapeCheck check;
        at::Tensor len;
        check_pair(check, pred, gt, lengths, &len);
        py::gil_scoped_release release;
        return ev::l1(pred, gt, len);
      },
      py::arg("pred"), py::arg("gt"), py::arg("lengths") = py::none(),
      "Per-frame L1 of every sequence, 1/N sum_t ||gt[t] - pred[t]||_1: [B].");
  m.def(
      "npss",
      [](const at::Tensor& pred, const at::Tensor& gt, std::optional<at::Tensor> lengths) {
        ShapeCheck check;
        at::Tensor len;
        check_pair(check, pred, gt, lengths, &len);
        py::gil_scoped_release release;
        return ev::npss(pred, gt, len);
      },
      py::arg("pred"), py::arg("gt"), py::arg("lengths") = py::none(),
      "NPSS as in the LaFAN1 benchmark on pred, gt [B, T, D] (FFT over T): a 0-dim tensor.");
  m.def(
      "npss_parts",
      [](const at::Tensor& pred, const at::Tensor& gt, std::optional<at::Tensor> lengths) {
        ShapeCheck check;
        at::Tensor len;
        check_pair(check, pred, gt, lengths, &len);
        py::gil_scoped_release release;
        auto p = ev::npss_parts(pred, gt, len);
        return std::make_pair(p.emd, p.weight);
      },
      py::arg("pred"), py::arg("gt"), py::arg("lengths") = py::none(),
      "(emd [B, D], weight [B, D]): NPSS = sum(emd * weight) / sum(weight), over any batches.");
  m.def(
      "l2p",
      [](const at::Tensor& pred, const at::Tensor& gt, const at::Tensor& mean,
         const at::Tensor& std) {
        ShapeCheck check;
        check(pred, "pred_positions", {"...", "J", "3"}, DtypeKind::kFloat);
        check(gt, "gt_positions", {"...", "J", "3"}, DtypeKind::kFloat);
        check.bind("J3", 3 * *check.size("J"), "3 J");
        check(mean, "mean", {"J3"}, DtypeKind::kFloat);
        check(std, "std", {"J3"}, DtypeKind::kFloat);
        if (pred.sizes() != gt.sizes()) {
          raise(PyExc_ValueError, "argument 'gt_positions': expected the shape of pred_positions " +
                                      shape_string(pred.sizes()) + ", got " +
                                      shape_string(gt.sizes()));
        }
        py::gil_scoped_release release;
        return ev::l2p(pred, gt, mean, std);
      },
      py::arg("pred_positions"), py::arg("gt_positions"), py::arg("mean"), py::arg("std"),
      "L2P of the LaFAN1 benchmark: global positions [..., J, 3] normalised by the training "
      "statistics mean, std [J*3] (joint-major), L2 over J*3, mean over the rest. 0-dim.");
  m.def(
      "l2q",
      [](const at::Tensor& pred, const at::Tensor& gt) {
        ShapeCheck check;
        check(pred, "pred_quats", {"...", "J", "4"}, DtypeKind::kFloat);
        check(gt, "gt_quats", {"...", "J", "4"}, DtypeKind::kFloat);
        if (pred.sizes() != gt.sizes()) {
          raise(PyExc_ValueError, "argument 'gt_quats': expected the shape of pred_quats " +
                                      shape_string(pred.sizes()) + ", got " +
                                      shape_string(gt.sizes()));
        }
        py::gil_scoped_release release;
        return ev::l2q(pred, gt);
      },
      py::arg("pred_quats"), py::arg("gt_quats"),
      "L2Q of the LaFAN1 benchmark: global quaternions [..., J, 4], L2 over J*4, mean. 0-dim.");

  // --- baselines ---
  auto batch_check = [](const rig::MaskedBatch& b) {
    ShapeCheck check;
    check(b.p_prev, "batch.p_prev", {"B", "N", "D"}, DtypeKind::kFloat);
    check(b.w, "batch.w", {"B", "N"}, DtypeKind::kFloat);
  };
  m.def(
      "zero_velocity",
      [batch_check](const rig::MaskedBatch& b) {
        batch_check(b);
        py::gil_scoped_release release;
        return ev::zero_velocity(b);
      },
      py::arg("batch"), "p_pred[t] = p_{l(t)} [B, N, D].");
  m.def(
      "linear",
      [batch_check](const rig::MaskedBatch& b) {
        batch_check(b);
        py::gil_scoped_release release;
        return ev::linear(b);
      },
      py::arg("batch"), "Linear interpolation of every slot (rotations as raw 6D).");
  m.def(
      "slerp",
      [batch_check](const rig::MaskedBatch& b, const rig::RigSchema& schema) {
        batch_check(b);
        ShapeCheck check;
        check.bind("D", schema.pose_dim(), "D of the schema");
        check(b.p_prev, "batch.p_prev", {"B", "N", "D"}, DtypeKind::kFloat);
        py::gil_scoped_release release;
        return ev::slerp(b, schema);
      },
      py::arg("batch"), py::arg("schema"),
      "Linear on translations/scales/scalars, quaternion SLERP on the schema's 6D blocks.");
  m.def(
      "spline",
      [batch_check](const rig::MaskedBatch& b, const std::string& tangents,
                    double clamp_tolerance) {
        batch_check(b);
        ev::SplineOptions o;
        const auto mode = rig::parse_tangent_mode(tangents);
        if (!mode) {
          raise(PyExc_ValueError,
                "argument 'tangents': expected 'auto', 'clamped', 'incoming' or 'blender', got '" +
                    tangents + "'");
        }
        o.tangents = *mode;
        o.clamp_tolerance = clamp_tolerance;
        py::gil_scoped_release release;
        return ev::spline(b, o);
      },
      py::arg("batch"), py::arg("tangents") = "auto", py::arg("clamp_tolerance") = 1e-3,
      "Spline through the keyposes, every slot independently: cubic Hermite with Maya-style auto\n"
      "or clamped tangents or each key's incoming secant, or 'blender': Blender's AUTO_CLAMPED\n"
      "Bezier. batch: MaskedBatch with p_prev, p_next [B, N, D]; returns [B, N, D].");
  m.def("baseline_names", &ev::baseline_names);

  py::class_<PyPredictor>(m, "Predictor",
                          "A model, baseline, checkpoint or Python callable behind one signature: "
                          "(batch: MaskedBatch, schema: RigSchema) -> p_pred [B, N, D].")
      .def(py::init([](const py::object& obj) { return make_predictor(obj); }),
           py::arg("predictor"))
      .def_readonly("label", &PyPredictor::label)
      .def_property_readonly("schema", [](const PyPredictor& p) { return p.subject.schema; })
      .def_property_readonly("normalizer",
                             [](const PyPredictor& p) { return p.subject.normalizer; })
      .def(
          "__call__",
          [](const PyPredictor& p, const rig::MaskedBatch& batch,
             std::optional<rig::RigSchema> schema) {
            if (!schema && !p.subject.schema) {
              raise(PyExc_ValueError, "argument 'schema': a baseline needs the rig schema");
            }
            const rig::RigSchema s = schema ? *schema : *p.subject.schema;
            EvalMode mode(p.model);
            py::gil_scoped_release release;
            torch::NoGradGuard no_grad;
            return p.subject.predictor(batch, s);
          },
          py::arg("batch"), py::arg("schema") = py::none());
  m.def(
      "baseline",
      [](const std::string& name) {
        const std::string prefix = "baseline:";
        return make_predictor(py::str(name.rfind(prefix, 0) == 0 ? name : prefix + name));
      },
      py::arg("name"),
      "A classical baseline by name: zero_velocity (step), linear, slerp, spline, "
      "spline_clamped, spline_incoming, spline_blender.");

  // --- evaluator ---
  py::class_<ev::EvalSequence>(m, "EvalSequence",
                               "One evaluation sequence: normalised ground truth and keyposes.")
      .def(py::init([](const std::string& name, const at::Tensor& pose, std::vector<int64_t> keys) {
             ShapeCheck check;
             check(pose, "pose", {"N", "D"}, DtypeKind::kFloat);
             return ev::EvalSequence{name, pose, std::move(keys)};
           }),
           py::arg("name"), py::arg("pose"), py::arg("keys"))
      .def_readwrite("name", &ev::EvalSequence::name)
      .def_readwrite("pose", &ev::EvalSequence::pose, "[N, D] normalised")
      .def_readwrite("keys", &ev::EvalSequence::keys);

  m.def(
      "evaluate_sequences",
      [](const std::vector<ev::EvalSequence>& sequences, const py::object& predictor,
         std::optional<rig::RigSchema> schema, int64_t batch_size, int num_threads) {
        auto p = make_predictor(predictor);
        if (!schema && !p.subject.schema) {
          raise(PyExc_ValueError, "argument 'schema': a baseline needs the rig schema");
        }
        const rig::RigSchema s = schema ? *schema : *p.subject.schema;
        ev::EvalOptions o;
        o.batch_size = batch_size;
        o.num_threads = num_threads;
        EvalMode mode(p.model);
        ev::EvalScores r;
        {
          py::gil_scoped_release release;
          r = ev::evaluate_sequences(sequences, p.subject.predictor, s, o);
        }
        return scores_dict(r, s);
      },
      py::arg("sequences"), py::arg("predictor"), py::arg("schema") = py::none(),
      py::arg("batch_size") = 32, py::arg("num_threads") = 0,
      "STL1, NPSS and plain L1 of a predictor (Model, baseline name, checkpoint path, Predictor "
      "or callable) on every frame of every sequence, batched as ais eval does. Returns "
      "{stl1, stl1_by_controller (largest first: controller, stl1, share), npss, l1, sequences, "
      "frames, keyposes}. schema defaults to the model's.");

  // --- LaFAN1 ---
  py::class_<ev::Lafan1Benchmark>(m, "Lafan1Benchmark", "The LaFAN1 protocol's data.")
      .def_property_readonly("position_mean",
                             [](const ev::Lafan1Benchmark& b) { return b.position_mean; })
      .def_property_readonly("position_std",
                             [](const ev::Lafan1Benchmark& b) { return b.position_std; })
      .def_readonly("train_windows", &ev::Lafan1Benchmark::train_windows)
      .def_property_readonly("test_windows",
                             [](const ev::Lafan1Benchmark& b) { return b.test.size(); })
      .def_property_readonly("joint_names",
                             [](const ev::Lafan1Benchmark& b) { return b.skeleton.joint_names; })
      .def_property_readonly("parents",
                             [](const ev::Lafan1Benchmark& b) { return b.skeleton.parents; })
      .def_property_readonly("offsets",
                             [](const ev::Lafan1Benchmark& b) { return b.skeleton.offsets; })
      .def_property_readonly(
          "test_local_quats", [](const ev::Lafan1Benchmark& b) { return b.test.local_quats; },
          "[W, T, J, 4] float64")
      .def_property_readonly(
          "test_root_positions", [](const ev::Lafan1Benchmark& b) { return b.test.root_positions; },
          "[W, T, 3]");
  m.def(
      "load_lafan1",
      [](const std::string& folder, std::vector<int64_t> gaps) {
        ev::Lafan1Options o;
        o.gaps = std::move(gaps);
        py::gil_scoped_release release;
        return ev::load_lafan1(folder, o);
      },
      py::arg("folder"), py::arg("gaps") = std::vector<int64_t>{5, 15, 30, 45},
      "The official split of a LaFAN1 folder (statistics from subjects 1-4, test subject 5).");
  m.def(
      "evaluate_lafan1",
      [](const ev::Lafan1Benchmark& bench, const py::object& predictor) {
        auto p = make_predictor(predictor);
        EvalMode mode(p.model);
        std::vector<ev::Lafan1GapResult> results;
        {
          py::gil_scoped_release release;
          torch::NoGradGuard no_grad;
          const auto lp = ev::lafan1_predictor(p.subject, bench.skeleton);
          results = ev::evaluate_lafan1(bench, lp);
        }
        py::list out;
        for (const auto& r : results) {
          py::dict d;
          d["gap"] = r.gap;
          d["windows"] = r.windows;
          d["l2p"] = r.l2p;
          d["l2q"] = r.l2q;
          d["npss"] = r.npss;
          out.append(d);
        }
        return out;
      },
      py::arg("bench"), py::arg("predictor"),
      "L2P, L2Q and NPSS per gap, as `ais eval --set lafan1`: baseline 'zero_velocity' and "
      "'slerp' are the benchmark's Zero-V and Interp; models run in their own rig. A Python "
      "callable gets raw poses in the benchmark's rig, unless it carries `schema` and "
      "`normalizer` attributes (copy them from the Predictor it wraps): then it gets normalised "
      "poses of that rig, as the model does.");
}

}  // namespace aislib::bindings

// aislib.models: models built by the CLI's factory from a dict or YAML, forward with the head's
// diagnostics, parameters as torch.nn.Parameter (the C++ tensors themselves), checkpoints.

#include <filesystem>
#include <memory>

#include "aislib/config/reader.h"
#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/precision.h"
#include "aislib/models/registry.h"
#include "aislib/train/config.h"
#include "aislib/zoo/zoo.h"
#include "common.h"
#include "py_model.h"
#include "register.h"

namespace aislib::bindings {

py::object as_parameter(const at::Tensor& t) {
  py::object obj = py::cast(t);
  static py::object parameter = py::module_::import("torch.nn").attr("Parameter");
  if (!py::isinstance(obj, parameter) || !obj.get_type().is(parameter)) {
    obj.attr("__class__") = parameter;
  }
  return obj;
}

namespace {

namespace models = aislib::models;
namespace zoo = aislib::zoo;

/// `with aislib.models.precision("bf16"):` sets this thread's GEMM precision for the block.
struct PrecisionScope {
  models::Precision requested;
  std::vector<std::unique_ptr<models::PrecisionGuard>> guards;  // one per (nested) __enter__
};

/// The `model` section of a document (or the whole document when it has no `model` key).
config::ModelConfig read_model(const config::Document& doc) {
  config::Diagnostics diag;
  auto root = doc.root(diag);
  config::ModelConfig c = root.has("model") ? models::read_model_config(root.section("model"))
                                            : models::read_model_config(root);
  diag.throw_if_any(doc.source());
  return c;
}

/// A model config from a dict, a YAML/JSON string or the path of a YAML file, with overrides.
config::ModelConfig model_config_from(const py::object& cfg, const py::object& overrides) {
  const auto ov = overrides_from_python(overrides);
  if (py::isinstance<py::str>(cfg) ||
      py::isinstance(cfg, py::module_::import("os").attr("PathLike"))) {
    const std::string s = py::str(py::module_::import("os").attr("fspath")(cfg));
    std::error_code ec;
    if (s.find('\n') == std::string::npos && std::filesystem::is_regular_file(s, ec)) {
      return read_model(train::load_document(s, ov));
    }
    auto doc = config::Document::from_string(s, "<yaml>");
    for (const auto& o : ov) doc.set(o);
    return read_model(doc);
  }
  if (!py::isinstance<py::dict>(cfg)) {
    raise(PyExc_TypeError,
          "argument 'config': expected a dict, a YAML string or the path of a YAML file");
  }
  auto doc = config::Document::from_string(from_python(cfg).dump(), "<dict>");
  for (const auto& o : ov) doc.set(o);
  return read_model(doc);
}

PyModelPtr build(const py::object& cfg, const std::optional<rig::RigSchema>& schema,
                 const py::object& overrides) {
  auto m = std::make_shared<PyModel>();
  m->config = model_config_from(cfg, overrides);
  m->schema = schema ? *schema : models::schema_from_config(m->config.rig);
  m->model = models::build_model(m->config, m->schema);
  return m;
}

PyModelPtr from_checkpoint(models::Checkpoint ck) {
  auto m = std::make_shared<PyModel>();
  m->model = ck.model;
  m->config = std::move(ck.config);
  m->schema = std::move(ck.schema);
  m->normalizer = std::move(ck.normalizer);
  m->metadata = std::move(ck.metadata);
  return m;
}

models::ModelOutput run_forward(PyModel& m, const rig::MaskedBatch& batch) {
  py::gil_scoped_release release;
  return m.model->forward(batch);
}

ShapeCheck model_check(const PyModel& m) {
  ShapeCheck check;
  check.bind("D", m.pose_dim(), "D of the model's rig");
  return check;
}

}  // namespace

void register_models(py::module_& root) {
  auto m = root.def_submodule("models", "Encoders + heads: S0 -> h -> p_pred, and checkpoints.");

  py::class_<models::ModelOutput>(
      m, "ModelOutput",
      "A forward's outputs, each [B, N, D] (0 on padding) or None when the head has no such "
      "quantity: p_pred, alpha (learned interpolation weights), beta (blending gate), p_interp "
      "(interpolation path), p_synth (MLP path).")
      .def_readonly("p_pred", &models::ModelOutput::p_pred)
      .def_readonly("alpha", &models::ModelOutput::alpha)
      .def_readonly("beta", &models::ModelOutput::beta)
      .def_readonly("p_interp", &models::ModelOutput::p_interp)
      .def_readonly("p_synth", &models::ModelOutput::p_synth)
      .def("as_dict",
           [](const models::ModelOutput& o) {
             py::dict d;
             d["p_pred"] = o.p_pred;
             d["alpha"] = o.alpha;
             d["beta"] = o.beta;
             d["p_interp"] = o.p_interp;
             d["p_synth"] = o.p_synth;
             return d;
           })
      .def("__repr__", [](const models::ModelOutput& o) {
        return "ModelOutput(p_pred=" + shape_string(o.p_pred.sizes()) + ")";
      });

  py::class_<PyModel, PyModelPtr>(
      m, "Model",
      "An aislib model (libtorch module). parameters() yields torch.nn.Parameter objects that are "
      "the C++ tensors themselves: torch.optim updates the C++ model, and gradients of a Python "
      "loss through forward() land in their .grad.")
      .def(
          "forward",
          [](PyModel& self, const at::Tensor& poses, std::optional<at::Tensor> keymask,
             std::optional<at::Tensor> lengths,
             std::optional<std::vector<std::vector<int64_t>>> keys) {
            auto check = model_check(self);
            check(poses, "poses", {"B", "N", "D"}, DtypeKind::kFloat32);
            const auto batch = masked_batch(check, poses, keymask, lengths, keys);
            return run_forward(self, batch);
          },
          py::arg("poses"), py::arg("keymask") = py::none(), py::arg("lengths") = py::none(),
          py::kw_only(), py::arg("keys") = py::none(),
          "poses [B, N, D] float32 (normalised pose space; only keypose frames are read), "
          "keymask [B, N] bool or keys (one index list per sequence), lengths [B] (default N). "
          "Returns a ModelOutput: p_pred and the diagnostics alpha, beta, p_interp, p_synth, each "
          "[B, N, D]. Under torch.no_grad() no graph is built.")
      .def("__call__", [](py::object self, py::args args,
                          py::kwargs kwargs) { return self.attr("forward")(*args, **kwargs); })
      .def(
          "forward_batch",
          [](PyModel& self, const rig::MaskedBatch& batch) {
            auto check = model_check(self);
            check(batch.s0, "batch.s0", {"B", "N", "D1"}, DtypeKind::kFloat32);
            check(batch.p_prev, "batch.p_prev", {"B", "N", "D"}, DtypeKind::kFloat32);
            check(batch.p_next, "batch.p_next", {"B", "N", "D"}, DtypeKind::kFloat32);
            check(batch.keymask, "batch.keymask", {"B", "N"}, DtypeKind::kBool);
            check(batch.valid, "batch.valid", {"B", "N"}, DtypeKind::kBool);
            check(batch.w, "batch.w", {"B", "N"}, DtypeKind::kFloat);
            check(batch.lengths, "batch.lengths", {"B"}, DtypeKind::kInteger);
            return run_forward(self, batch);
          },
          py::arg("batch"), "Forward on a MaskedBatch (e.g. from aislib.train.training_batch).")
      .def(
          "named_parameters",
          [](PyModel& self) {
            py::list out;
            for (const auto& item : self.model->named_parameters(true)) {
              out.append(py::make_tuple(item.key(), as_parameter(item.value())));
            }
            return out;
          },
          "[(name, torch.nn.Parameter)] in the module's order; each IS the C++ tensor.")
      .def(
          "parameters",
          [](PyModel& self) {
            py::list out;
            for (const auto& t : self.model->parameters(true)) out.append(as_parameter(t));
            return out;
          },
          "The parameters as torch.nn.Parameter (the C++ tensors), for torch.optim.")
      .def(
          "state_dict",
          [](PyModel& self) {
            py::dict d;
            for (const auto& item : self.model->named_parameters(true)) {
              d[py::str(item.key())] = item.value().detach();
            }
            for (const auto& item : self.model->named_buffers(true)) {
              d[py::str(item.key())] = item.value().detach();
            }
            return d;
          },
          "{name: tensor} (detached views sharing the C++ storage).")
      .def(
          "train",
          [](py::object self, bool mode) {
            self.cast<PyModel&>().model->train(mode);
            return self;
          },
          py::arg("mode") = true)
      .def("eval",
           [](py::object self) {
             self.cast<PyModel&>().model->eval();
             return self;
           })
      .def_property_readonly("training",
                             [](const PyModel& self) { return self.model->is_training(); })
      .def(
          "zero_grad",
          [](PyModel& self, bool set_to_none) {
            for (auto& p : self.model->parameters(true)) {
              if (!p.grad().defined()) continue;
              if (set_to_none) {
                p.mutable_grad() = at::Tensor();
              } else {
                p.mutable_grad().detach_().zero_();
              }
            }
          },
          py::arg("set_to_none") = true)
      .def_property_readonly("pose_dim", &PyModel::pose_dim, "D")
      .def_property_readonly("schema", [](const PyModel& self) { return self.schema; })
      .def_property_readonly(
          "config", [](const PyModel& self) { return to_python(config::to_json(self.config)); },
          "The model config as a dict (as written into checkpoints).")
      .def_property(
          "normalizer", [](const PyModel& self) { return self.normalizer; },
          [](PyModel& self, std::optional<rig::Normalizer> n) { self.normalizer = std::move(n); },
          "The normalisation statistics saved with the model (None if none).")
      .def_property(
          "interpolated", [](const PyModel& self) { return self.model->options.interpolated(); },
          [](PyModel& self, const std::vector<int64_t>& slots) {
            self.model->options.interpolated(slots);
          },
          "Slots predicted by interpolation alone, saved in checkpoints (ais train sets them to "
          "the normaliser's constant_slots).")
      .def_property(
          "metadata", [](const PyModel& self) { return to_python(self.metadata); },
          [](PyModel& self, const py::object& j) { self.metadata = from_python(j); })
      .def_property_readonly("encoder_name",
                             [](const PyModel& self) { return self.model->encoder->name(); })
      .def_property_readonly("head_name",
                             [](const PyModel& self) { return self.model->head->name(); })
      .def("num_parameters",
           [](const PyModel& self) { return models::count_parameters(*self.model); })
      .def(
          "summary", [](const PyModel& self) { return models::summarize(*self.model); },
          "The module tree and a table of parameter counts.")
      .def(
          "to_valid_rotations",
          [](const PyModel& self, const at::Tensor& p) {
            auto check = model_check(self);
            check(p, "p", {"...", "D"}, DtypeKind::kFloat);
            py::gil_scoped_release release;
            return models::to_valid_rotations(p, models::PoseLayout::from_schema(self.schema));
          },
          py::arg("p"), "p [..., D] with every 6D block made a valid rotation (Gram-Schmidt).")
      .def(
          "load_weights",
          [](PyModel& self, const std::string& path) {
            py::gil_scoped_release release;
            models::load_weights(path, *self.model);
          },
          py::arg("path"),
          "Loads a checkpoint's weights into this model; aislib.CheckpointError naming the first "
          "parameter that is missing or has another shape.")
      .def("__repr__", [](const PyModel& self) {
        return "Model(encoder=" + self.model->encoder->name() +
               ", head=" + self.model->head->name() + ", D=" + std::to_string(self.pose_dim()) +
               ", parameters=" + std::to_string(models::count_parameters(*self.model)) + ")";
      });

  m.def("build_model", &build, py::arg("config"), py::arg("schema") = py::none(),
        py::arg("overrides") = py::none(),
        "A model from a dict (the `model` section, or a whole config with a `model` key), a "
        "YAML/JSON string or a YAML file path, through the CLI's factory (same keys, defaults and "
        "checks; aislib.ConfigError lists every problem). The rig is `schema` when given, else "
        "the config's model.rig. overrides: {'head.name': 'direct'} or ['a.b=value'] applied to "
        "the document first (paths as in the document, e.g. model.head.name for a full config).");
  m.def(
      "load_checkpoint",
      [](const std::string& path) {
        models::Checkpoint ck;
        {
          py::gil_scoped_release release;
          ck = models::load_checkpoint(zoo::resolve(path));
        }
        return from_checkpoint(std::move(ck));
      },
      py::arg("path"),
      "The model of a checkpoint file (the CLI's format) or of zoo:NAME (verified against the "
      "zoo's sha256), in eval mode, with its rig, normaliser and metadata.");
  m.def(
      "save_checkpoint",
      [](const std::string& path, PyModel& model, std::optional<rig::Normalizer> normalizer,
         const py::object& metadata) {
        const auto meta = metadata.is_none() ? model.metadata : from_python(metadata);
        const auto* n =
            normalizer ? &*normalizer : (model.normalizer ? &*model.normalizer : nullptr);
        py::gil_scoped_release release;
        models::save_checkpoint(path, *model.model, model.config, model.schema, n, meta);
      },
      py::arg("path"), py::arg("model"), py::arg("normalizer") = py::none(),
      py::arg("metadata") = py::none(),
      "Writes the CLI's checkpoint format (readable by `ais eval --model PATH`). normalizer and "
      "metadata default to the model's.");
  m.def("bf16_supported", &models::bf16_supported,
        "Whether bf16 GEMMs run natively here: the CPU reports avx512_bf16 and "
        "AISLIB_DISABLE_BF16 is unset or 0.");
  m.def(
      "resolve_precision",
      [](const std::string& name) {
        return models::precision_name(models::resolve_precision(name));
      },
      py::arg("name"),
      "The precision a request for `name` ('fp32' | 'bf16') gets here: 'bf16' falls back to "
      "'fp32', with a logged warning, where bf16_supported() is false. ValueError on an unknown "
      "name.");
  m.def(
      "gemm_precision", []() { return models::precision_name(models::gemm_precision()); },
      "This thread's GEMM precision for model calls: 'fp32' unless inside `precision('bf16')`.");
  py::class_<PrecisionScope>(
      m, "precision",
      "Context manager: the models' GEMMs in this thread run in `name` ('fp32' | 'bf16': bf16 "
      "operands, fp32 accumulation, weights, cell state and outputs) inside the block; bf16 "
      "falls back to fp32 with a warning where bf16_supported() is false. A forward pass run "
      "inside keeps its precision for its backward. Tensors in and out stay float32.\n\n"
      "    with aislib.models.precision('bf16') as p:   # p: the precision it got\n"
      "        out = model(batch)")
      .def(py::init([](const std::string& name) {
             return PrecisionScope{models::parse_precision(name), {}};
           }),
           py::arg("name"))
      .def("__enter__",
           [](PrecisionScope& s) {
             const auto p = models::resolve_precision(s.requested);
             s.guards.push_back(std::make_unique<models::PrecisionGuard>(p));
             return models::precision_name(p);
           })
      .def("__exit__", [](PrecisionScope& s, const py::args&) {
        if (!s.guards.empty()) s.guards.pop_back();
      });
  m.def("encoder_names", []() { return models::encoder_registry().names(); });
  m.def("head_names", []() { return models::head_registry().names(); });
}

}  // namespace aislib::bindings

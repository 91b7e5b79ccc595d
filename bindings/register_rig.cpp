// aislib.rig: the controller schema and pose vector p ∈ R^D, clips, normalisation, and the
// masked network input (S0, p_prev, p_next).
#include "aislib/rig/clip.h"
#include "aislib/rig/curve_paths.h"
#include "aislib/rig/masking.h"
#include "aislib/rig/schema.h"
#include "common.h"
#include "register.h"

namespace aislib::bindings {

void register_rig(py::module_& root) {
  auto m = root.def_submodule("rig", "Rig schema, pose vectors, clips, normalisation, masking.");
  namespace rig = aislib::rig;

  py::enum_<rig::AttributeKind>(m, "AttributeKind")
      .value("translation", rig::AttributeKind::kTranslation)
      .value("rotation", rig::AttributeKind::kRotation)
      .value("scale", rig::AttributeKind::kScale)
      .value("scalar", rig::AttributeKind::kScalar)
      .value("discrete", rig::AttributeKind::kDiscrete);
  m.def("attribute_width", &rig::attribute_width, py::arg("kind"),
        "Slots in p: translation 3, rotation 6 (6D), scale 3, scalar 1, discrete 0.");

  py::class_<rig::Attribute>(m, "Attribute")
      .def(py::init([](const std::string& name, rig::AttributeKind kind, int num_states) {
             return rig::Attribute{name, kind, num_states};
           }),
           py::arg("name"), py::arg("kind"), py::arg("num_states") = 0)
      .def_readwrite("name", &rig::Attribute::name)
      .def_readwrite("kind", &rig::Attribute::kind)
      .def_readwrite("num_states", &rig::Attribute::num_states, "discrete only")
      .def("__repr__", [](const rig::Attribute& a) {
        return "Attribute('" + a.name + "', " + rig::to_string(a.kind) + ")";
      });
  py::class_<rig::Controller>(m, "Controller")
      .def(py::init([](const std::string& name, std::vector<rig::Attribute> attributes) {
             return rig::Controller{name, std::move(attributes)};
           }),
           py::arg("name"), py::arg("attributes"))
      .def_readwrite("name", &rig::Controller::name)
      .def_readwrite("attributes", &rig::Controller::attributes)
      .def("__repr__", [](const rig::Controller& c) {
        return "Controller('" + c.name + "', " + std::to_string(c.attributes.size()) +
               " attributes)";
      });
  py::class_<rig::PoseSlice>(m, "PoseSlice", "Where one continuous attribute lives in p.")
      .def_readonly("controller", &rig::PoseSlice::controller)
      .def_readonly("attribute", &rig::PoseSlice::attribute)
      .def_readonly("offset", &rig::PoseSlice::offset, "first slot in p")
      .def_readonly("width", &rig::PoseSlice::width)
      .def_readonly("kind", &rig::PoseSlice::kind)
      .def("__repr__", [](const rig::PoseSlice& s) {
        return "PoseSlice(offset=" + std::to_string(s.offset) +
               ", width=" + std::to_string(s.width) + ", " + rig::to_string(s.kind) + ")";
      });

  py::class_<rig::RigSchema>(m, "RigSchema",
                             "The controllers of a rig and the layout of p ∈ R^D (translation 3, "
                             "rotation 6D, scale 3, scalar 1 slots in schema order).")
      .def(py::init<>())
      .def(py::init<std::vector<rig::Controller>>(), py::arg("controllers"))
      .def("add_controller", &rig::RigSchema::add_controller, py::arg("controller"))
      .def_property_readonly("controllers", &rig::RigSchema::controllers)
      .def_property_readonly("pose_dim", &rig::RigSchema::pose_dim, "D")
      .def_property_readonly("discrete_dim", &rig::RigSchema::discrete_dim)
      .def_property_readonly("slices", &rig::RigSchema::slices)
      .def("rotation_offsets", &rig::RigSchema::rotation_offsets,
           "First slot of every 6D rotation block.")
      .def("rotation_mask", &rig::RigSchema::rotation_mask)
      .def("normalised_mask", &rig::RigSchema::normalised_mask,
           "True on translation and scale slots (normalised by 3 std).")
      .def("dimension_names", &rig::RigSchema::dimension_names, "e.g. 'Hips.rotate[2]'")
      .def("slice", &rig::RigSchema::slice, py::arg("controller"), py::arg("attribute"))
      .def("find_controller", &rig::RigSchema::find_controller, py::arg("name"),
           "Index of the controller, -1 if absent.")
      .def("difference", &rig::RigSchema::difference, py::arg("other"))
      .def("__eq__", [](const rig::RigSchema& a, const rig::RigSchema& b) { return a == b; })
      .def("to_json", [](const rig::RigSchema& s) { return to_python(s.to_json()); })
      .def_static(
          "from_json",
          [](const py::object& j) { return rig::RigSchema::from_json(from_python(j)); },
          py::arg("json"))
      .def("__repr__", [](const rig::RigSchema& s) {
        return "RigSchema(" + std::to_string(s.controllers().size()) +
               " controllers, D=" + std::to_string(s.pose_dim()) + ")";
      });

  py::class_<rig::Skeleton>(m, "Skeleton", "The skeleton of a BVH clip (for FK and BVH export).")
      .def_readonly("joint_names", &rig::Skeleton::joint_names)
      .def_readonly("parents", &rig::Skeleton::parents)
      .def_readonly("offsets", &rig::Skeleton::offsets, "[J, 3] float64")
      .def_readonly("root_joint", &rig::Skeleton::root_joint);

  py::class_<rig::Clip>(m, "Clip",
                        "A clip as a rig: the dense poses p_0..p_{N-1}, discrete attributes and "
                        "the production keyposes. Tensors are shared with C++ (no copies).")
      .def(py::init<>())
      .def_readwrite("name", &rig::Clip::name)
      .def_readwrite("source", &rig::Clip::source)
      .def_readwrite("fps", &rig::Clip::fps)
      .def_readwrite("schema", &rig::Clip::schema)
      .def_readwrite("pose", &rig::Clip::pose,
                     "[N, D] float32, unnormalised (file units, rotations 6D)")
      .def_readwrite("discrete", &rig::Clip::discrete, "[N, M] int64")
      .def_readwrite("production_keys", &rig::Clip::production_keys)
      .def_readwrite("root_controller", &rig::Clip::root_controller)
      .def_readwrite("skeleton", &rig::Clip::skeleton)
      .def_property_readonly("num_frames", &rig::Clip::num_frames)
      .def("__repr__", [](const rig::Clip& c) {
        return "Clip('" + c.name + "', " + std::to_string(c.num_frames()) +
               " frames, D=" + std::to_string(c.schema.pose_dim()) + ")";
      });

  m.def("clip_from_bvh", &rig::clip_from_bvh, py::arg("bvh"), py::arg("source") = "",
        py::call_guard<py::gil_scoped_release>());
  m.def("clip_to_bvh", &rig::clip_to_bvh, py::arg("clip"),
        py::call_guard<py::gil_scoped_release>());
  m.def(
      "clip_from_curves",
      [](const io::CurveClip& curves, const std::optional<rig::RigSchema>& target) {
        py::gil_scoped_release release;
        return rig::clip_from_curves(curves, target ? &*target : nullptr);
      },
      py::arg("curves"), py::arg("target") = py::none(),
      "A curve file as a rig clip, laid out on `target` when given.");
  m.attr("OBJECT_CONTROLLER") = rig::kObjectController;
  m.def("union_schema", &rig::union_schema, py::arg("schemas"));
  m.def("joint_positions", &rig::joint_positions, py::arg("clip"),
        py::call_guard<py::gil_scoped_release>(),
        "Global joint positions [N, J, 3] float64 of a skeleton clip (FK).");
  m.def(
      "make_root_relative",
      [](const at::Tensor& pose, const rig::RigSchema& schema, int root_controller) {
        ShapeCheck check;
        check.bind("D", schema.pose_dim(), "D of the schema");
        if (pose.defined() && pose.dim() == 3) {
          check(pose, "pose", {"B", "N", "D"}, DtypeKind::kFloat);
        } else {
          check(pose, "pose", {"N", "D"}, DtypeKind::kFloat);
        }
        py::gil_scoped_release release;
        return rig::make_root_relative(pose, schema, root_controller);
      },
      py::arg("pose"), py::arg("schema"), py::arg("root_controller"),
      "pose [N, D] or [B, N, D] with the root controller's translation relative to frame 0.");

  py::class_<rig::StdFloors>(m, "StdFloors",
                             "The std floor of every attribute kind (docs/data.md): a slot whose "
                             "training std is below it is constant.")
      .def(py::init<>())
      .def_readwrite("translation", &rig::StdFloors::translation,
                     "fraction of the rig's translation scale (largest translation std)")
      .def_readwrite("rotation", &rig::StdFloors::rotation, "6D units; not normalised")
      .def_readwrite("scale", &rig::StdFloors::scale, "dimensionless")
      .def_readwrite("scalar", &rig::StdFloors::scalar, "the property's units; not normalised");

  py::class_<rig::Normalizer>(m, "Normalizer",
                              "p' = (p - mean) / (3 std) on translation and scale slots.")
      .def(py::init<>())
      .def_static(
          "fit",
          [](const std::vector<at::Tensor>& poses, const rig::RigSchema& schema,
             const rig::StdFloors& floors) {
            ShapeCheck check;
            check.bind("D", schema.pose_dim(), "D of the schema");
            for (size_t i = 0; i < poses.size(); ++i) {
              check(poses[i], "training_poses[" + std::to_string(i) + "]", {"...", "D"},
                    DtypeKind::kFloat);
            }
            py::gil_scoped_release release;
            return rig::Normalizer::fit(poses, schema, floors);
          },
          py::arg("training_poses"), py::arg("schema"), py::arg("floors") = rig::StdFloors())
      .def(
          "normalise",
          [](const rig::Normalizer& n, const at::Tensor& pose) {
            ShapeCheck check;
            if (!n.defined())
              raise(PyExc_ValueError, "the normaliser is empty: use Normalizer.fit");
            check.bind("D", n.mean().size(0), "D of the normaliser");
            check(pose, "pose", {"...", "D"}, DtypeKind::kFloat);
            py::gil_scoped_release release;
            return n.normalise(pose);
          },
          py::arg("pose"), "pose [..., D] -> normalised [..., D].")
      .def(
          "denormalise",
          [](const rig::Normalizer& n, const at::Tensor& pose) {
            ShapeCheck check;
            if (!n.defined())
              raise(PyExc_ValueError, "the normaliser is empty: use Normalizer.fit");
            check.bind("D", n.mean().size(0), "D of the normaliser");
            check(pose, "pose", {"...", "D"}, DtypeKind::kFloat);
            py::gil_scoped_release release;
            return n.denormalise(pose);
          },
          py::arg("pose"))
      .def_property_readonly("mean", &rig::Normalizer::mean, "[D] float32, 0 on rotations")
      .def_property_readonly("scale", &rig::Normalizer::scale, "[D] float32 = 3 std")
      .def_property_readonly("constant_slots", &rig::Normalizer::constant_slots,
                             "Slots constant in the training data, increasing (predicted by "
                             "interpolation alone)")
      .def("defined", &rig::Normalizer::defined)
      .def("to_json", [](const rig::Normalizer& n) { return to_python(n.to_json()); })
      .def_static(
          "from_json",
          [](const py::object& j) { return rig::Normalizer::from_json(from_python(j)); },
          py::arg("json"))
      .def("save", &rig::Normalizer::save, py::arg("path"))
      .def_static("load", &rig::Normalizer::load, py::arg("path"));

  py::class_<rig::MaskedBatch>(
      m, "MaskedBatch",
      "Everything a model needs about one padded batch (B sequences of up to N frames).")
      .def(py::init<>())
      .def_readwrite("s0", &rig::MaskedBatch::s0,
                     "[B, N, D+1]: [p_t, 0] at keyposes, [0_D, 1] elsewhere, 0 on padding")
      .def_readwrite("keymask", &rig::MaskedBatch::keymask, "[B, N] bool")
      .def_readwrite("valid", &rig::MaskedBatch::valid, "[B, N] bool: real frames")
      .def_readwrite("lengths", &rig::MaskedBatch::lengths, "[B] int64")
      .def_readwrite("prev_index", &rig::MaskedBatch::prev_index, "[B, N] int64: l(t)")
      .def_readwrite("next_index", &rig::MaskedBatch::next_index, "[B, N] int64: r(t)")
      .def_readwrite("p_prev", &rig::MaskedBatch::p_prev, "[B, N, D] = p_{l(t)}")
      .def_readwrite("p_next", &rig::MaskedBatch::p_next, "[B, N, D] = p_{r(t)}")
      .def_readwrite("w", &rig::MaskedBatch::w, "[B, N]: (t - l(t)) / (r(t) - l(t))")
      .def_property_readonly(
          "pose_dim",
          [](const rig::MaskedBatch& b) { return b.p_prev.defined() ? b.p_prev.size(-1) : 0; })
      .def("__repr__", [](const rig::MaskedBatch& b) {
        return "MaskedBatch(s0=" + (b.s0.defined() ? shape_string(b.s0.sizes()) : "None") + ")";
      });

  m.def(
      "make_masked_batch",
      [](const at::Tensor& poses, std::optional<at::Tensor> keymask,
         std::optional<at::Tensor> lengths, std::optional<std::vector<std::vector<int64_t>>> keys) {
        ShapeCheck check;
        return masked_batch(check, poses, keymask, lengths, keys);
      },
      py::arg("poses"), py::arg("keymask") = py::none(), py::arg("lengths") = py::none(),
      py::kw_only(), py::arg("keys") = py::none(),
      "S0, p_prev, p_next, w of poses [B, N, D] (float) with keyposes as keymask [B, N] bool or "
      "keys (one index list per sequence); lengths [B] (default N). Frames 0 and lengths[b]-1 "
      "are always keyposes.");
  m.def("keymask_from_indices", &rig::keymask_from_indices, py::arg("keys"), py::arg("num_frames"),
        "Boolean mask [N] from sorted keypose indices.");
  m.def(
      "hold_discrete",
      [](const at::Tensor& discrete, const std::vector<int64_t>& keys) {
        ShapeCheck check;
        check(discrete, "discrete", {"N", "M"}, DtypeKind::kAny);
        return rig::hold_discrete(discrete, keys);
      },
      py::arg("discrete"), py::arg("keys"),
      "Discrete attributes [N, M] held from the last input keypose: out[t] = discrete[l(t)].");
}

}  // namespace aislib::bindings

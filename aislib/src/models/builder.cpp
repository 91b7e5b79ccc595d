#include "aislib/models/builder.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "aislib/models/mlp.h"
#include "aislib/models/registry.h"
#include "aislib/rig/clip.h"

namespace aislib::models {

config::ModelChoices model_choices() {
  return {encoder_registry().names(), head_registry().names(), mlp_activation_names()};
}

config::ModelConfig read_model_config(config::Section model) {
  return config::read_model_config(std::move(model), model_choices());
}

config::ModelConfig load_model_config(const std::string& path,
                                      const std::vector<std::string>& overrides) {
  auto doc = config::Document::from_file(path);
  for (const auto& o : overrides) doc.set(o);
  config::Diagnostics diag;
  auto root = doc.root(diag);
  auto config = read_model_config(root.section("model"));
  diag.throw_if_any(path);
  return config;
}

config::ModelConfig model_config_from_json(const nlohmann::json& j, const std::string& source) {
  auto doc = config::Document::from_string(nlohmann::json{{"model", j}}.dump(), source);
  config::Diagnostics diag;
  auto config = read_model_config(doc.root(diag).section("model"));
  diag.throw_if_any(source);
  return config;
}

rig::RigSchema schema_from_config(const config::RigConfig& rig) {
  if (rig.empty()) {
    throw config::ConfigError(
        "model config", {{"model.rig", 0,
                          "no pose layout: give a schema file (schema: rig.json) or a synthetic "
                          "layout (rotations, translations, scales, scalars)"}});
  }
  if (!rig.schema_file.empty()) {
    const std::string text = core::read_text_file(rig.schema_file);
    try {
      return rig::RigSchema::from_json(nlohmann::json::parse(text));
    } catch (const std::exception& e) {
      throw core::Error(core::ErrorClass::kConfig,
                        "rig schema " + rig.schema_file + ": " + e.what());
    }
  }
  rig::RigSchema schema;
  auto add = [&](const char* prefix, const char* attribute, rig::AttributeKind kind, int64_t n) {
    for (int64_t i = 0; i < n; ++i) {
      schema.add_controller({std::string(prefix) + std::to_string(i), {{attribute, kind, 0}}});
    }
  };
  add("rot", "rotate", rig::AttributeKind::kRotation, rig.rotations);
  add("trans", "translate", rig::AttributeKind::kTranslation, rig.translations);
  add("scale", "scale", rig::AttributeKind::kScale, rig.scales);
  add("scalar", "value", rig::AttributeKind::kScalar, rig.scalars);
  return schema;
}

namespace {
/// The tangents of the head's spline path (config::HeadConfig::interpolation); none for "linear".
std::optional<rig::TangentMode> spline_tangents(const config::HeadConfig& head) {
  if (head.interpolation == "linear") return std::nullopt;
  const auto mode = rig::parse_spline_name(head.interpolation);
  if (!mode) throw std::invalid_argument("unknown interpolation path '" + head.interpolation + "'");
  return *mode;
}
}  // namespace

HeadOptions head_options(const config::HeadConfig& head, int64_t hidden_dim,
                         const PoseLayout& layout) {
  return HeadOptions(hidden_dim, layout)
      .mlp_depth(head.mlp.depth)
      .mlp_width(head.mlp.width)
      .mlp_activation(head.mlp.activation)
      .mlp_dropout(head.mlp.dropout)
      .interpolation_prior(head.interpolation_prior)
      .residual_synthesis(head.synthesis == "residual")
      .spline_interpolation(spline_tangents(head).has_value())
      .spline_tangents(spline_tangents(head).value_or(rig::TangentMode::kAuto))
      .spline_gate(head.spline_gate)
      .diffusion(head.condmdi);
}

Model build_model(const config::ModelConfig& config, const rig::RigSchema& schema,
                  const rig::Normalizer* normalizer) {
  const auto layout = PoseLayout::from_schema(schema);
  const int64_t inputs = layout.pose_dim + 1 + (config.time_features ? kTimeFeatures : 0);
  auto encoder = encoder_registry().get(config.encoder.name)(config.encoder, inputs);
  auto head = head_registry().get(config.head.name)(
      head_options(config.head, encoder->output_dim(), layout));
  auto options =
      ModelOptions().enforce_keyposes(config.enforce_keyposes).time_features(config.time_features);
  if (normalizer != nullptr) options.interpolated(normalizer->constant_slots());
  // The constant slots take the head's own fixed path: linear interpolation, or its spline.
  options.interpolated_spline(spline_tangents(config.head));
  if (config.recentre) {
    std::vector<int64_t> slots;
    for (const auto& s : schema.slices()) {
      if (s.kind != rig::AttributeKind::kTranslation) continue;
      for (int i = 0; i < s.width; ++i) slots.push_back(s.offset + i);
    }
    std::sort(slots.begin(), slots.end());
    options.recentred(slots);
  }
  return Model(encoder, head, options);
}

}  // namespace aislib::models

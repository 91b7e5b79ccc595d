#include "aislib/config/model_config.h"

#include <filesystem>
#include <nlohmann/json.hpp>

namespace aislib::config {
namespace {

MlpConfig read_mlp(Section s, const ModelChoices& choices) {
  MlpConfig c;
  c.depth = s.integer("depth", c.depth, Bounds<int64_t>::at_least(1));
  c.width = s.integer("width", c.width, Bounds<int64_t>::at_least(1));
  c.activation = s.choice("activation", c.activation, choices.activations, "activation");
  c.dropout = s.number("dropout", c.dropout, Bounds<double>::half_open(0.0, 1.0));
  s.finish();
  return c;
}

BiLstmConfig read_bilstm(Section s) {
  BiLstmConfig c;
  c.layers = s.integer("layers", c.layers, Bounds<int64_t>::at_least(1));
  c.hidden = s.integer("hidden", c.hidden, Bounds<int64_t>::at_least(1));
  c.dropout = s.number("dropout", c.dropout, Bounds<double>::half_open(0.0, 1.0));
  c.input_projection =
      s.integer("input_projection", c.input_projection, Bounds<int64_t>::at_least(0));
  s.finish();
  return c;
}

TransformerConfig read_transformer(Section s) {
  TransformerConfig c;
  c.layers = s.integer("layers", c.layers, Bounds<int64_t>::at_least(1));
  c.heads = s.integer("heads", c.heads, Bounds<int64_t>::at_least(1));
  c.width = s.integer("width", c.width, Bounds<int64_t>::at_least(1));
  c.feedforward = s.integer("feedforward", c.feedforward, Bounds<int64_t>::at_least(1));
  c.dropout = s.number("dropout", c.dropout, Bounds<double>::half_open(0.0, 1.0));
  c.positions = s.choice("positions", c.positions, {"sinusoidal", "learned"}, "position encoding");
  c.max_length = s.integer("max_length", c.max_length, Bounds<int64_t>::at_least(1));
  c.activation = s.choice("activation", c.activation, {"relu", "gelu"}, "activation");
  if (c.width % c.heads != 0) {
    s.report("heads", "must divide the width (" + std::to_string(c.width) + "), got " +
                          std::to_string(c.heads));
  }
  if (c.positions == "sinusoidal" && c.width % 2 != 0) {
    s.report("width", "sinusoidal positions need an even width, got " + std::to_string(c.width));
  }
  s.finish();
  return c;
}

RigConfig read_rig(Section s) {
  RigConfig c;
  c.schema_file = s.string("schema", c.schema_file);
  if (!c.schema_file.empty() && !s.base_dir().empty() &&
      std::filesystem::path(c.schema_file).is_relative()) {
    c.schema_file =
        (std::filesystem::path(s.base_dir()) / c.schema_file).lexically_normal().string();
  }
  c.rotations = s.integer("rotations", 0, Bounds<int64_t>::at_least(0));
  c.translations = s.integer("translations", 0, Bounds<int64_t>::at_least(0));
  c.scales = s.integer("scales", 0, Bounds<int64_t>::at_least(0));
  c.scalars = s.integer("scalars", 0, Bounds<int64_t>::at_least(0));
  if (!c.schema_file.empty() && c.synthetic_pose_dim() > 0) {
    s.report("schema",
             "give either a schema file or a synthetic layout (rotations, "
             "translations, scales, scalars), not both");
  }
  s.finish();
  return c;
}

}  // namespace

ModelConfig read_model_config(Section model, const ModelChoices& choices) {
  ModelConfig c;
  c.rig = read_rig(model.section("rig"));

  Section enc = model.section("encoder");
  c.encoder.name = enc.choice("name", c.encoder.name, choices.encoders, "encoder");
  c.encoder.bilstm = read_bilstm(enc.section("bilstm"));
  c.encoder.transformer = read_transformer(enc.section("transformer"));
  enc.finish();

  Section head = model.section("head");
  c.head.name = head.choice("name", c.head.name, choices.heads, "head");
  c.head.mlp = read_mlp(head.section("mlp"), choices);
  head.finish();

  c.enforce_keyposes = model.boolean("enforce_keyposes", c.enforce_keyposes);
  model.finish();
  return c;
}

nlohmann::json to_json(const ModelConfig& c) {
  nlohmann::json rig = {{"rotations", c.rig.rotations},
                        {"translations", c.rig.translations},
                        {"scales", c.rig.scales},
                        {"scalars", c.rig.scalars}};
  if (!c.rig.schema_file.empty()) rig["schema"] = c.rig.schema_file;
  const auto& b = c.encoder.bilstm;
  const auto& t = c.encoder.transformer;
  const auto& m = c.head.mlp;
  return {
      {"rig", rig},
      {"encoder",
       {{"name", c.encoder.name},
        {"bilstm",
         {{"layers", b.layers},
          {"hidden", b.hidden},
          {"dropout", b.dropout},
          {"input_projection", b.input_projection}}},
        {"transformer",
         {{"layers", t.layers},
          {"heads", t.heads},
          {"width", t.width},
          {"feedforward", t.feedforward},
          {"dropout", t.dropout},
          {"positions", t.positions},
          {"max_length", t.max_length},
          {"activation", t.activation}}}}},
      {"head",
       {{"name", c.head.name},
        {"mlp",
         {{"depth", m.depth},
          {"width", m.width},
          {"activation", m.activation},
          {"dropout", m.dropout}}}}},
      {"enforce_keyposes", c.enforce_keyposes},
  };
}

}  // namespace aislib::config

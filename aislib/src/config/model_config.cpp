#include "aislib/config/model_config.h"

#include <algorithm>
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

DeltaInterpolatorConfig read_delta_interpolator(Section s) {
  DeltaInterpolatorConfig c;
  c.width = s.integer("width", c.width, Bounds<int64_t>::at_least(1));
  c.blocks = s.integer("blocks", c.blocks, Bounds<int64_t>::at_least(1));
  c.heads = s.integer("heads", c.heads, Bounds<int64_t>::at_least(1));
  c.mlp_layers = s.integer("mlp_layers", c.mlp_layers, Bounds<int64_t>::at_least(1));
  c.dropout = s.number("dropout", c.dropout, Bounds<double>::half_open(0.0, 1.0));
  c.embedding_dim = s.integer("embedding_dim", c.embedding_dim, Bounds<int64_t>::at_least(1));
  c.table_size = s.integer("table_size", c.table_size, Bounds<int64_t>::at_least(2));
  if (c.embedding_dim % 2 != 0) {
    s.report("embedding_dim",
             "must be even (sinusoidal time features), got " + std::to_string(c.embedding_dim));
  }
  if (c.width % c.heads != 0) {
    s.report("heads", "must divide the width (" + std::to_string(c.width) + "), got " +
                          std::to_string(c.heads));
  }
  s.finish();
  return c;
}

CitlConfig read_citl(Section s) {
  CitlConfig c;
  c.width = s.integer("width", c.width, Bounds<int64_t>::at_least(1));
  c.heads = s.integer("heads", c.heads, Bounds<int64_t>::at_least(1));
  c.encoder_layers = s.integer("encoder_layers", c.encoder_layers, Bounds<int64_t>::at_least(1));
  c.generator_layers =
      s.integer("generator_layers", c.generator_layers, Bounds<int64_t>::at_least(1));
  c.decoder_layers = s.integer("decoder_layers", c.decoder_layers, Bounds<int64_t>::at_least(1));
  c.feedforward = s.integer("feedforward", c.feedforward, Bounds<int64_t>::at_least(1));
  c.dropout = s.number("dropout", c.dropout, Bounds<double>::half_open(0.0, 1.0));
  c.max_distance = s.integer("max_distance", c.max_distance, Bounds<int64_t>::at_least(1));
  c.decoder_conv = s.integer("decoder_conv", c.decoder_conv, Bounds<int64_t>::at_least(0));
  if (c.decoder_conv % 2 == 0 && c.decoder_conv != 0) {
    s.report("decoder_conv",
             "must be 0 (none) or an odd kernel size, got " + std::to_string(c.decoder_conv));
  }
  if (c.width % c.heads != 0) {
    s.report("heads", "must divide the width (" + std::to_string(c.width) + "), got " +
                          std::to_string(c.heads));
  }
  s.finish();
  return c;
}

DiffusionConfig read_diffusion(Section s) {
  DiffusionConfig c;
  c.width = s.integer("width", c.width, Bounds<int64_t>::at_least(1));
  if (s.has("multipliers")) {
    std::vector<int64_t> multipliers;
    for (const auto& m : s.strings("multipliers", {})) {
      size_t used = 0;
      int64_t v = 0;
      try {
        v = std::stoll(m, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != m.size() || v < 1) {
        s.report("multipliers", "expected a list of positive integers, got '" + m + "'");
        multipliers.clear();
        break;
      }
      multipliers.push_back(v);
    }
    if (!multipliers.empty()) c.multipliers = multipliers;
  }
  c.groups = s.integer("groups", c.groups, Bounds<int64_t>::at_least(1));
  c.dropout = s.number("dropout", c.dropout, Bounds<double>::half_open(0.0, 1.0));
  c.diffusion_steps = s.integer("diffusion_steps", c.diffusion_steps, Bounds<int64_t>::at_least(1));
  c.sampler = s.choice("sampler", c.sampler, {"ddpm", "ddim"}, "sampler");
  c.sample_steps = s.integer("sample_steps", c.sample_steps, Bounds<int64_t>::at_least(1));
  c.guidance = s.number("guidance", c.guidance, Bounds<double>::at_least(0.0));
  c.uncond_prob = s.number("uncond_prob", c.uncond_prob, Bounds<double>::half_open(0.0, 1.0));
  c.seed = s.integer("seed", c.seed, Bounds<int64_t>::at_least(0));
  if (c.width % 2 != 0) {
    s.report("width", "must be even (sinusoidal time embedding), got " + std::to_string(c.width));
  }
  if (c.width % c.groups != 0) {
    s.report("groups", "must divide the width (" + std::to_string(c.width) + "), got " +
                           std::to_string(c.groups));
  }
  if (c.sample_steps > c.diffusion_steps) {
    s.report("sample_steps", "must not exceed diffusion_steps (" +
                                 std::to_string(c.diffusion_steps) + "), got " +
                                 std::to_string(c.sample_steps));
  }
  for (int64_t m : c.multipliers) {
    if ((c.width * m) % c.groups != 0) {
      s.report("groups", "must divide every level's channels (width " + std::to_string(c.width) +
                             " x multiplier " + std::to_string(m) + "), got " +
                             std::to_string(c.groups));
      break;
    }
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
  c.encoder.delta_interpolator = read_delta_interpolator(enc.section("delta_interpolator"));
  c.encoder.citl = read_citl(enc.section("citl"));
  enc.finish();

  Section head = model.section("head");
  c.head.name = head.choice("name", c.head.name, choices.heads, "head");
  c.head.mlp = read_mlp(head.section("mlp"), choices);
  c.head.condmdi = read_diffusion(head.section("condmdi"));
  c.head.interpolation_prior = head.boolean("interpolation_prior", c.head.interpolation_prior);
  const std::vector<std::string> learned_interpolation = {"ais", "interp_only", "interp_offset"};
  if (c.head.interpolation_prior &&
      std::find(learned_interpolation.begin(), learned_interpolation.end(), c.head.name) ==
          learned_interpolation.end()) {
    head.report(
        "interpolation_prior",
        "only for heads with a learned interpolation (ais, interp_only, interp_offset), not '" +
            c.head.name + "'");
  }
  c.head.synthesis =
      head.choice("synthesis", c.head.synthesis, {"absolute", "residual"}, "synthesis path");
  if (c.head.synthesis == "residual" && c.head.name != "ais") {
    head.report("synthesis",
                "residual synthesis is for the ais head only, not '" + c.head.name + "'");
  }
  c.head.interpolation =
      head.choice("interpolation", c.head.interpolation,
                  {"linear", "spline", "spline_incoming", "spline_blender"}, "interpolation path");
  if (c.head.interpolation != "linear" &&
      std::find(learned_interpolation.begin(), learned_interpolation.end(), c.head.name) ==
          learned_interpolation.end()) {
    head.report("interpolation",
                "the spline path is for heads with a learned interpolation (ais, interp_only, "
                "interp_offset), not '" +
                    c.head.name + "'");
  }
  c.head.spline_gate = head.boolean("spline_gate", c.head.spline_gate);
  if (c.head.spline_gate && (c.head.name != "ais" || c.head.interpolation == "linear")) {
    head.report("spline_gate",
                "the spline gate is for the ais head with a spline interpolation path, not '" +
                    c.head.name + "' with interpolation '" + c.head.interpolation + "'");
  }
  head.finish();

  c.enforce_keyposes = model.boolean("enforce_keyposes", c.enforce_keyposes);
  c.time_features = model.boolean("time_features", c.time_features);
  c.recentre = model.boolean("recentre", c.recentre);
  // These encoders read S0's last column as the mask and embed time themselves.
  if (c.time_features && (c.encoder.name == "delta_interpolator" || c.encoder.name == "citl")) {
    model.report("time_features",
                 "only for encoders that read S0 as a plain feature sequence (bilstm, "
                 "transformer, identity); " +
                     c.encoder.name + " embeds time itself");
  }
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
  const auto& di = c.encoder.delta_interpolator;
  const auto& ci = c.encoder.citl;
  const auto& df = c.head.condmdi;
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
          {"activation", t.activation}}},
        {"delta_interpolator",
         {{"width", di.width},
          {"blocks", di.blocks},
          {"heads", di.heads},
          {"mlp_layers", di.mlp_layers},
          {"dropout", di.dropout},
          {"embedding_dim", di.embedding_dim},
          {"table_size", di.table_size}}},
        {"citl",
         {{"width", ci.width},
          {"heads", ci.heads},
          {"encoder_layers", ci.encoder_layers},
          {"generator_layers", ci.generator_layers},
          {"decoder_layers", ci.decoder_layers},
          {"feedforward", ci.feedforward},
          {"dropout", ci.dropout},
          {"max_distance", ci.max_distance},
          {"decoder_conv", ci.decoder_conv}}}}},
      {"head",
       {{"name", c.head.name},
        {"mlp",
         {{"depth", m.depth},
          {"width", m.width},
          {"activation", m.activation},
          {"dropout", m.dropout}}},
        {"condmdi",
         {{"width", df.width},
          {"multipliers", df.multipliers},
          {"groups", df.groups},
          {"dropout", df.dropout},
          {"diffusion_steps", df.diffusion_steps},
          {"sampler", df.sampler},
          {"sample_steps", df.sample_steps},
          {"guidance", df.guidance},
          {"uncond_prob", df.uncond_prob},
          {"seed", df.seed}}},
        {"interpolation_prior", c.head.interpolation_prior},
        {"synthesis", c.head.synthesis},
        {"interpolation", c.head.interpolation},
        {"spline_gate", c.head.spline_gate}}},
      {"enforce_keyposes", c.enforce_keyposes},
      {"time_features", c.time_features},
      {"recentre", c.recentre},
  };
}

}  // namespace aislib::config

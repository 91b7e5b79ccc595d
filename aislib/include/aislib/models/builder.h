#pragma once
// Config -> options -> modules. The only place where a ModelConfig meets the modules.

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "aislib/config/model_config.h"
#include "aislib/models/model.h"
#include "aislib/rig/schema.h"

namespace aislib::rig {
class Normalizer;
}

namespace aislib::models {

/// The names a config may use, from the registries and the MLP activation table.
config::ModelChoices model_choices();

/// Reads a `model` section against the registries (see config::read_model_config).
config::ModelConfig read_model_config(config::Section model);

/// Reads the `model` section of a YAML file after applying "a.b=value" overrides; other top-level
/// sections are left to their own readers. Throws config::ConfigError listing every problem,
/// core::ParseError on malformed YAML.
config::ModelConfig load_model_config(const std::string& path,
                                      const std::vector<std::string>& overrides = {});

/// Reads a config written by config::to_json (e.g. from a checkpoint); `source` names it in errors.
config::ModelConfig model_config_from_json(const nlohmann::json& j, const std::string& source);

/// The rig of a config: the schema file, or the synthetic layout (controllers rot<i>.rotate,
/// trans<i>.translate, scale<i>.scale, scalar<i>.value, in that order). Throws config::ConfigError
/// at model.rig when the config gives neither, core::Error(kConfig) for an unreadable schema file.
rig::RigSchema schema_from_config(const config::RigConfig& rig);

HeadOptions head_options(const config::HeadConfig& head, int64_t hidden_dim,
                         const PoseLayout& layout);

/// Encoder and head from the registries, D from the schema. With the training statistics, the
/// slots they find constant are predicted by interpolation alone (ModelOptions::interpolated).
Model build_model(const config::ModelConfig& config, const rig::RigSchema& schema,
                  const rig::Normalizer* normalizer = nullptr);

}  // namespace aislib::models

#pragma once
// The model section of a YAML config as a plain, validated struct. Torch-free. The struct never
// reaches a module: aislib/models/builder.h turns it into module options. Defaults follow the
// paper where it says something (Bi-LSTM, 2 layers, 256 hidden units per direction, AIS head);
// every other default is our choice, documented in docs/models.md.

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "aislib/config/reader.h"

namespace aislib::config {

/// The MLPs of every head (MLP^alpha, MLP^synth, MLP^beta, offsets) share these settings.
struct MlpConfig {
  int64_t depth = 2;                ///< number of linear layers (1 = a single linear map)
  int64_t width = 256;              ///< width of the hidden layers
  std::string activation = "relu";  ///< see models::mlp_activation_names()
  double dropout = 0.0;             ///< after each hidden activation
};

struct BiLstmConfig {
  int64_t layers = 2;            ///< paper
  int64_t hidden = 256;          ///< per direction (paper); H = 2 * hidden
  double dropout = 0.0;          ///< between LSTM layers
  int64_t input_projection = 0;  ///< 0: S0 feeds the LSTM; else a linear map D+1 -> this first
};

struct TransformerConfig {
  int64_t layers = 4;
  int64_t heads = 8;
  int64_t width = 256;  ///< model width, H
  int64_t feedforward = 1024;
  double dropout = 0.1;
  std::string positions = "sinusoidal";  ///< sinusoidal | learned
  int64_t max_length = 1024;             ///< learned positions only: the longest sequence
  std::string activation = "relu";       ///< relu | gelu
};

struct EncoderConfig {
  std::string name = "bilstm";    ///< a registered encoder (models::encoder_registry())
  BiLstmConfig bilstm;            ///< used when name = bilstm
  TransformerConfig transformer;  ///< used when name = transformer
};

struct HeadConfig {
  std::string name = "ais";  ///< a registered head (models::head_registry())
  MlpConfig mlp;
};

/// Where the pose layout (D, which slots are 6D rotations) comes from when no dataset gives it:
/// either a rig schema JSON file (RigSchema::to_json), or a synthetic layout of `rotations` 6D
/// blocks, then `translations` and `scales` 3-vectors, then `scalars` single values.
struct RigConfig {
  std::string schema_file;  ///< resolved against the config file's folder; "" = none
  int64_t rotations = 0;
  int64_t translations = 0;
  int64_t scales = 0;
  int64_t scalars = 0;

  bool empty() const {
    return schema_file.empty() && rotations + translations + scales + scalars == 0;
  }
  int64_t synthetic_pose_dim() const {
    return 6 * rotations + 3 * (translations + scales) + scalars;
  }
};

struct ModelConfig {
  RigConfig rig;
  EncoderConfig encoder;
  HeadConfig head;
  /// Writes the input keyposes back into p_pred at key frames (exact keypose fidelity).
  bool enforce_keyposes = true;
};

/// The names a model config may choose from (filled from the registries by the models layer,
/// so that this reader stays independent of it).
struct ModelChoices {
  std::vector<std::string> encoders;
  std::vector<std::string> heads;
  std::vector<std::string> activations;
};

/// Reads the `model` section (all keys optional, defaults above); issues go to the section's
/// Diagnostics. Calls finish() on every section it reads.
ModelConfig read_model_config(Section model, const ModelChoices& choices);

/// The config as JSON, every field written (the one writer; read back with read_model_config on
/// Document::from_string(json.dump())).
nlohmann::json to_json(const ModelConfig& config);

}  // namespace aislib::config

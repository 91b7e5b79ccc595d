#pragma once
// One checkpoint file holds everything needed to rebuild a model that predicts identically: the
// weights, the model config, the rig schema, and (optionally) the normalisation statistics.
//
// Format (little-endian, no pickles; see docs/models.md):
//   [0, 8)    magic "AISLIBCK"
//   [8, 12)   uint32 format version (1)
//   [12, 16)  uint32 flags (0)
//   [16, 24)  uint64 H, the JSON header's size in bytes
//   [24, 32)  uint64 total file size in bytes
//   [32, 32+H) JSON header: {"model": config, "schema": RigSchema, "normalizer": .. | null,
//              "metadata": .., "tensors": [{"name", "dtype", "shape", "offset", "bytes"}],
//              "interpolated": [slots] when the model has some (ModelOptions::interpolated)}
//   zero padding to a multiple of 64, then the raw tensor data (offsets relative to its start,
//   each a multiple of 64), then a uint64 FNV-1a-64 checksum of every preceding byte.
// Files are written to a temporary file beside the target, fsync'ed and renamed (atomic).

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "aislib/config/model_config.h"
#include "aislib/core/error.h"
#include "aislib/models/model.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/schema.h"

namespace aislib::models {

/// An unreadable, corrupt or inconsistent checkpoint; the message names the file.
class CheckpointError : public core::Error {
 public:
  explicit CheckpointError(const std::string& message)
      : core::Error(core::ErrorClass::kCheckpoint, message) {}
};

struct Checkpoint {
  config::ModelConfig config;
  rig::RigSchema schema;
  std::optional<rig::Normalizer> normalizer;
  nlohmann::json metadata;  ///< whatever the caller saved (e.g. training step); null if none
  /// Rebuilt from config + schema, with the saved model's interpolated slots
  /// (ModelOptions::interpolated), weights loaded, in eval mode.
  Model model{nullptr};
};

/// Saves `model`, which must be the model build_model(config, schema) makes up to its
/// interpolated slots, which are saved with it (checked: the file must load). Throws
/// CheckpointError / core::IoError naming the file.
void save_checkpoint(const std::string& path, const ModelImpl& model,
                     const config::ModelConfig& config, const rig::RigSchema& schema,
                     const rig::Normalizer* normalizer = nullptr,
                     const nlohmann::json& metadata = nullptr);

/// Rebuilds the model from the file alone. Never executes code from the file: the header is JSON,
/// the weights raw little-endian data. Rejected with CheckpointError naming the file: a bad
/// checksum, a truncated file, a stored config that does not validate or describes a model larger
/// than the file's tensor data, and tensors that disagree with the model the config builds
/// (missing, extra, other shape or dtype).
Checkpoint load_checkpoint(const std::string& path);
/// As load_checkpoint, from the bytes of a file; `source` names it in errors.
Checkpoint load_checkpoint_bytes(std::string bytes, const std::string& source);

/// Throws core::DataError when data of pose dimension `data_dim` cannot go through the checkpoint's
/// model: "dimension mismatch: <what> has D = 9 but checkpoint <source> was trained on D = 12".
void require_pose_dim(const Checkpoint& checkpoint, const std::string& source, int64_t data_dim,
                      const std::string& what = "the data");

/// Loads the weights into an existing model. Fails (CheckpointError) on the first parameter, in
/// the model's order, that is missing or has another shape or dtype, naming it and both shapes;
/// also when the file has parameters the model lacks.
void load_weights(const std::string& path, ModelImpl& model);

/// The JSON header alone (after verifying the checksum).
nlohmann::json read_checkpoint_header(const std::string& path);

/// FNV-1a 64-bit hash.
uint64_t fnv1a64(const void* data, size_t size, uint64_t seed = 0xcbf29ce484222325ull);

}  // namespace aislib::models

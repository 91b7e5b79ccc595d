#pragma once
// The model zoo (docs/models.md, "Model zoo"): trained checkpoints known by name, `zoo:NAME`
// wherever a checkpoint path is accepted. Torch-free.
//
// A zoo folder holds `index.yaml` and one folder per model, `NAME/model.ckpt` with the run's
// `config.json` and `meta.json` beside it (so the training window and the seed travel with it).
// The folders searched, first match wins:
//   1. the user zoo: $AISLIB_MODELS, else $XDG_DATA_HOME/aislib/models, else
//      ~/.local/share/aislib/models (`ais model register` writes there);
//   2. the shipped zoo: `models/` of the source tree aislib was built from.
// A zoo checkpoint is verified against the index's sha256 before it is loaded.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "aislib/rig/schema.h"

namespace aislib::zoo {

/// The rig a model was trained on, as the index records it.
struct RigInfo {
  std::string schema_hash;  ///< schema_hash() of the checkpoint's schema
  int controllers = 0;
  int pose_dim = 0;
};

struct Entry {
  std::string name;
  std::string file;    ///< relative to the zoo folder, e.g. "quaternius_male/model.ckpt"
  std::string sha256;  ///< of the checkpoint file, 64 lowercase hex digits
  int64_t bytes = 0;
  std::string description;
  RigInfo rig;
  std::string data;     ///< what it was trained on
  std::string licence;  ///< the training data's licence
  std::string trained_command;
  std::string trained_revision;
  std::string held_out;  ///< what its scores are measured on
  /// Scores on the held-out set: "prod.stl1", "rand.npss", "lafan1.l2p.15", ... (flatten_scores).
  std::map<std::string, double> scores;
  std::string score_command;  ///< the `ais eval` command line that measures them
  /// The command that makes the data score_command reads when that data is generated, not on
  /// disk (e.g. `ais generate ... --out runs/zoo/x_data`); "" when there is none.
  std::string prepare_command;

  std::string folder;  ///< the zoo folder it was read from (not stored)
  /// folder / file.
  std::string path() const;
};

/// "zoo:NAME" -> NAME; std::nullopt for anything else (a plain path).
std::optional<std::string> zoo_name(const std::string& spec);

/// The user zoo folder (see the top of this file); it may not exist yet.
std::string user_dir();
/// The shipped zoo folder (`models/` of the source tree).
std::string shipped_dir();
/// The folders searched, in order: user_dir(), shipped_dir().
std::vector<std::string> search_dirs();

/// The entries of one folder's index.yaml; empty when the folder has none. Throws
/// core::ParseError (file, line) on a malformed index and core::Error (kConfig) naming the entry
/// and field when a field is missing or of the wrong type.
std::vector<Entry> read_index(const std::string& folder);
/// Writes the folder's index.yaml (atomically), entries sorted by name.
void write_index(const std::string& folder, std::vector<Entry> entries);

/// Every model of search_dirs(); a user entry hides a shipped one of the same name.
std::vector<Entry> list();
/// The entry named `name`; an unknown name throws core::Error (kUsage): "unknown zoo model 'x'
/// (known: a, b; did you mean 'a'?)", with the folders searched.
Entry find(const std::string& name);

/// Throws models::CheckpointError-class core::Error (kCheckpoint, exit 6) naming the file when
/// it is missing or its sha256 differs from the index's.
void verify(const Entry& entry);

/// A checkpoint spec to a file path: "zoo:NAME" -> find(NAME), verified, its path; anything else
/// is returned unchanged.
std::string resolve(const std::string& spec);

/// A stable hash of a rig schema: the first 16 hex digits of the sha256 of its JSON.
std::string schema_hash(const rig::RigSchema& schema);

/// The schema stored in a zoo model's checkpoint (its header only; verified first).
rig::RigSchema entry_schema(const Entry& entry);

/// True when `controllers` is not empty and every one of them is a controller of `schema`: a
/// model of that schema can in-between an action animating them (the schema's other controllers
/// take rest values). An action keys only some of a rig's controllers, so this, not equality, is
/// what "the model fits the armature's action" means.
bool rig_covers(const rig::RigSchema& schema, const std::vector<std::string>& controllers);

/// The run folder of a checkpoint: its folder or one of the two above it that holds a
/// config.json (a run directory, or a zoo model's folder); std::nullopt when there is none.
std::optional<std::string> run_folder(const std::string& checkpoint);

/// `ais eval --json`'s report -> scores: sets.S.{stl1,npss} -> "S.stl1", "S.npss"; the LaFAN1
/// gaps -> "lafan1.l2p.N", "lafan1.l2q.N", "lafan1.npss.N".
std::map<std::string, double> flatten_scores(const std::string& eval_report_json);

struct RegisterOptions {
  std::string name;
  std::string folder;  ///< "" = user_dir()
  std::string description;
  std::string data;
  std::string licence;
  std::string held_out;
  std::string trained_command;
  std::string prepare_command;  ///< Entry::prepare_command
  bool replace = false;         ///< replace an entry of the same name instead of failing
};

/// Copies `checkpoint` to FOLDER/NAME/model.ckpt (with config.json and meta.json of its run
/// folder, the checkpoint's folder or one of its two parents, when there is one), fills the entry
/// (sha256, size, rig from the checkpoint, revision from meta.json) and adds it to the folder's
/// index. A name must be [A-Za-z0-9_.-]+. An existing name fails unless `replace`.
Entry register_model(const std::string& checkpoint, const RegisterOptions& options);

/// Sets the scores and score command of a registered model from `ais eval --json`'s report (its
/// provenance.command is the score command).
Entry set_scores(const std::string& folder, const std::string& name,
                 const std::string& eval_report_json);

}  // namespace aislib::zoo

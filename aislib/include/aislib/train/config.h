#pragma once
// The run config: data, model, schedule, training and evaluation sections of one YAML file, as
// plain validated structs. Torch-free. Configs reach modules only through builders.

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "aislib/config/model_config.h"
#include "aislib/config/reader.h"
#include "aislib/schedules/registry.h"

namespace aislib::train {

/// Where the clips come from.
struct DataConfig {
  /// "generated": the production-style generator (data.generator); "files": data.paths.
  std::string source = "generated";
  std::vector<std::string> paths;  ///< files, folders or globs (resolved against the config's folder)
  std::string prefer = "auto";     ///< see data::LoadOptions::prefer
  /// A clip file that fails to load: "error" stops (the file's error), "skip" leaves it out,
  /// logs it and lists it in meta.json.
  std::string on_bad_file = "error";
  // Generator (source = generated).
  double hours = 0.25;        ///< amount of animation to generate
  int64_t pose_dim = 64;      ///< approximate D of the generated rig
  uint64_t generator_seed = 1;
  std::string style = "studio";  ///< a generator style preset (data::SyntheticStyle::preset_names())
  // Windows and split.
  int64_t window = 64;         ///< training window length in frames (paper: 224)
  int64_t eval_window = 64;    ///< evaluation window length
  int64_t eval_stride = 64;    ///< evaluation windows every this many frames
  double test_fraction = 0.05; ///< share of clips held out (paper: 5%)
  std::string
      test_pattern;  ///< if set, clips whose name it matches (a regex search) are the test set
  double val_fraction = 0.05;  ///< share of training clips used for validation
  /// If set, validation holds out whole groups of training clips, val_fraction being the share
  /// of groups: clips whose names give the same match of this regular expression (its first
  /// capture group when it has one) are one group; a clip it does not match is a group alone.
  /// `_([A-Za-z]+)$` groups the Quaternius clips by action, so that validation, like a
  /// leave-one-action-out test, scores actions that training never saw on either character.
  std::string val_group;
  uint64_t split_seed = 0;
  /// Add a left/right mirrored copy of every training clip (rig/mirror.h; skeleton clips only),
  /// the LaFAN1 literature's augmentation. Validation and test clips are never mirrored.
  bool mirror = false;
  std::string mirror_world_axis = "x";     ///< see rig::MirrorOptions
  std::string mirror_local_axis = "auto";  ///< see rig::MirrorOptions
  /// Turn every training and validation window about Y so that the root faces +X at this window
  /// frame (rig::face_root_forward), as the LaFAN1 benchmark prepares its test windows (its frame
  /// 9, the last context frame); -1 leaves windows as they are. Needs a root rotation.
  int64_t facing_frame = -1;
};

struct OptimConfig {
  std::string optimizer = "adam";  ///< adam | adamw
  double lr = 1e-3;
  double weight_decay = 0.0;  ///< never applied to the loss's sigma_d
  double beta1 = 0.9;
  double beta2 = 0.999;
  int64_t warmup_steps = 100;       ///< linear warm-up from 0
  std::string lr_schedule = "cosine";  ///< cosine | step | constant
  int64_t step_every = 1000;        ///< step schedule: multiply by step_gamma every this many steps
  double step_gamma = 0.1;
  double min_lr_ratio = 0.01;       ///< cosine decays to lr * min_lr_ratio
  double grad_clip = 1.0;           ///< max global gradient norm; 0 = off
};

struct TrainConfig {
  int64_t steps = 2000;
  int64_t batch_size = 16;
  OptimConfig optim;
  std::string loss = "uncertainty";   ///< uncertainty | l1
  std::string loss_frames = "all";    ///< all | non_keyposes
  /// frames: one mean over every loss frame of the batch (the default); sequences: each
  /// sequence's mean, then the mean over sequences, so that a batch's short transitions weigh as
  /// much as its long ones; inverse_length: each sequence's mean weighted by 1 / its length, so
  /// that it weighs by its error relative to interpolation (train::LossReduction; the FK position
  /// loss follows it).
  std::string loss_reduction = "frames";
  /// Weight of the forward-kinematics position loss (train/fk_loss.h) added to the pose loss;
  /// 0 = off (the paper). Skeleton clips only.
  double fk_loss_weight = 0.0;
  /// What validation (best checkpoint, early stopping) measures: "stl1" on the validation windows
  /// with the training schedule's keyposes; "keyframe_sets": STL1 on the same windows with the
  /// test's keyframe sets' keys (eval.sets among algo, rand, prod), the mean of the sets' means,
  /// the same keys whatever the model's training schedule (what `ais tune` compares models on);
  /// or "lafan1_l2p": the LaFAN1 protocol's L2P, averaged over its gaps, on windows of the
  /// validation clips (held out of the training subjects).
  std::string val_metric = "stl1";
  int64_t val_every = 250;            ///< validate (and checkpoint) every this many steps
  /// Validate the starting model too (step 0), so that the best checkpoint is never worse on
  /// validation than the start: for heads that start at a baseline (the interpolation prior).
  bool val_at_start = false;
  int64_t log_every = 25;
  int64_t early_stop_patience = 0;    ///< validations without improvement before stopping; 0 = off
  uint64_t seed = 0;
  int64_t workers = 2;                ///< background data-preparation threads
  int64_t prefetch = 4;               ///< batches prepared ahead
  int64_t threads = 0;                ///< torch intra-op threads; 0 = all cores
  /// GEMM precision of training, validation and the run's test evaluation (models/precision.h):
  /// fp32, or bf16 operands with fp32 accumulation, master weights, optimiser state, cell state
  /// and loss. bf16 falls back to fp32, with a warning, on CPUs without avx512_bf16.
  std::string precision = "fp32";
};

struct EvalConfig {
  /// algo | rand | prod (generated or curve data) and/or lafan1 (the LaFAN1 benchmark protocol:
  /// L2P, L2Q and NPSS at gaps 5/15/30/45 on the subject-5 windows of `lafan1_folder`).
  std::vector<std::string> sets = {"algo", "rand", "prod"};
  std::string lafan1_folder;  ///< "" = the first of data.paths
  double rand_ratio = 0.9;   ///< the Rand set's masked-frame ratio (paper)
  uint64_t seed = 1234;      ///< fixed seed of the Rand set
  int64_t batch_size = 32;
};

struct RunConfig {
  std::string name = "run";
  DataConfig data;
  config::ModelConfig model;
  schedules::ScheduleOptions schedule;  ///< the training keypose schedule
  TrainConfig train;
  EvalConfig eval;
};

/// Reads a run config from a parsed document (all sections; unknown keys, wrong types and bad
/// values are collected and thrown together as config::ConfigError). `allow` lists top-level
/// keys other readers own (e.g. "experiment").
RunConfig read_run_config(const config::Document& doc, const std::vector<std::string>& allow = {});

/// Loads a YAML file (following `defaults:` includes), applies "a.b=value" overrides, reads it.
config::Document load_document(const std::string& path, const std::vector<std::string>& overrides = {});
RunConfig load_run_config(const std::string& path, const std::vector<std::string>& overrides = {});

/// Every field, as JSON (the resolved config written into each run directory).
nlohmann::json to_json(const RunConfig& config);

/// The train.val_metric values: stl1, keyframe_sets, lafan1_l2p.
const std::vector<std::string>& val_metric_names();

/// A train.val_metric as logs and summaries name it: "STL1" for stl1, else the key itself.
std::string val_metric_label(const std::string& val_metric);

/// schedule section <-> ScheduleOptions, shared by training and evaluation.
schedules::ScheduleOptions read_schedule_options(config::Section s);
nlohmann::json schedule_to_json(const schedules::ScheduleOptions& o);

}  // namespace aislib::train

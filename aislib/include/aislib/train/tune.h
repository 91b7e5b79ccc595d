#pragma once
// Hyperparameter search (docs/tuning.md): the `tune:` block of an experiment file, validated like
// the rest of the config (every problem at once, with its YAML path). The search itself runs on
// Optuna in Python (python/aislib/tune.py; `ais tune` hands over to it): this side reads the block
// and gives each trial's overrides and run config. Torch-free.
//
//   tune:
//     trials: 50                   # per study: one study per tuned variant
//     seed: 0                      # every trial's train.seed (default: the first experiment seed)
//     objective: {metric: stl1, direction: minimize}   # a validation metric (train.val_metric)
//     sampler: {name: tpe, seed: 0, startup_trials: 10}
//     pruner: {name: median, startup_trials: 5, warmup_steps: 0}
//     space:                       # searched for every tuned variant
//       train.optim.lr: {type: float, low: 1.0e-4, high: 1.0e-2, log: true}
//     variants:                    # the variants tuned (default: all), each with its own space
//       citl: {model.encoder.citl.width: {type: categorical, choices: [64, 128]}}

#include <cstdint>
#include <string>
#include <vector>

#include "aislib/train/config.h"
#include "aislib/train/experiment.h"

namespace aislib::train {

/// One dimension of a search space, over any key of the run config.
struct TuneParam {
  std::string key;   ///< e.g. train.optim.lr
  std::string type;  ///< float | int | categorical
  double low = 0;    ///< float, int: the range [low, high]
  double high = 0;
  bool log = false;                  ///< sampled on a log scale (low > 0)
  double step = 0;                   ///< the grid of [low, high]; 0: none (float) or 1 (int)
  std::vector<std::string> choices;  ///< categorical: each choice as YAML text ("64", "[1, 2]")
};

/// One study: the search over one variant of the experiment.
struct TuneStudy {
  std::string variant;
  std::vector<std::string> overrides;  ///< the variant's own
  std::vector<TuneParam> space;        ///< tune.space, then tune.variants.<variant>
};

struct TuneSpec {
  ExperimentSpec experiment;    ///< the experiment the block belongs to (its runs unused)
  int64_t trials = 50;          ///< per study
  uint64_t seed = 0;            ///< train.seed of every trial
  std::string metric = "stl1";  ///< the trainer's validation metric: stl1 | keyframe_sets | lafan1_l2p
  std::string direction = "minimize";
  std::string sampler = "tpe";  ///< tpe | random
  uint64_t sampler_seed = 0;
  int64_t sampler_startup_trials = 10;  ///< TPE: random trials before the model
  std::string pruner = "median";        ///< median | none
  int64_t pruner_startup_trials = 5;    ///< trials that finish before any is pruned
  int64_t pruner_warmup_steps = 0;      ///< training steps before a trial may be pruned
  std::vector<TuneStudy> studies;
};

/// Reads the experiment file and its `tune:` block; `overrides` as for read_experiment, plus
/// "tune.a.b=value". Each search key is checked against the run config of each variant it is
/// tuned for, at the ends of its range and with every choice. Throws config::ConfigError with
/// every problem of the block (and of the experiment) at once.
TuneSpec read_tune(const std::string& path, const std::vector<std::string>& overrides = {});

/// The overrides of one of its trials, applied after the experiment's base overrides (its scale
/// and the command line): the command line's run overrides, the variant's, the objective's
/// train.val_metric, then `params`. What best.yaml lists for the variant.
std::vector<std::string> tune_trial_overrides(const TuneSpec& spec, const TuneStudy& study,
                                              const std::vector<std::string>& params);

/// The run config of a trial (`params` as for tune_trial_overrides), named `name`, with
/// train.seed = spec.seed.
RunConfig tune_trial_config(const TuneSpec& spec, const TuneStudy& study,
                            const std::vector<std::string>& params, const std::string& name);

}  // namespace aislib::train

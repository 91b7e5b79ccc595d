#pragma once
// The trainer: mini-batches from the background pipeline, Adam/AdamW with warm-up and cosine or
// step decay, gradient clipping, validation STL1, best/last checkpoints written atomically,
// resumable bit for bit, SIGINT/SIGTERM save before exit.
//
// Run directory layout:
//   config.yaml, config.json     the resolved config
//   meta.json                    git revision, seed, torch version, threads, start, skipped files
//   metrics.jsonl                one JSON object per logged step / validation
//   checkpoints/step_XXXXXXXX/   model.ckpt + state.pt (optimizer, sigma, counters)
//   last -> checkpoints/step_... the newest complete checkpoint (an atomically replaced symlink)
//   best.ckpt                    the model with the best validation STL1
//   done                         written when training finished

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "aislib/train/config.h"
#include "aislib/train/pipeline.h"

namespace aislib::train {

struct TrainerOptions {
  std::string run_dir;
  bool resume = false;  ///< continue from run_dir/last when it exists
  bool quiet = false;   ///< no progress line
  /// Called with every record written to metrics.jsonl.
  std::function<void(const nlohmann::json&)> on_log;
  /// Stop (as if interrupted) after this many steps of this process; 0 = never. For tests.
  int64_t stop_after = 0;
};

struct TrainResult {
  int64_t step = 0;  ///< steps done in total
  double best_val_stl1 = 0;
  std::string best_checkpoint;
  std::string last_checkpoint;
  bool finished = false;     ///< reached train.steps or stopped early
  bool stopped_early = false;
  bool interrupted = false;  ///< SIGINT/SIGTERM (a checkpoint was saved)
  double data_wait_fraction = 0;  ///< share of step time spent waiting for data
  double windows_per_second = 0;
};

/// Trains config.model on data; see the layout above. Throws core::Error on a NaN/Inf loss with
/// the step, the batch's clips and the last good checkpoint.
TrainResult train(const RunConfig& config, const PreparedData& data, const TrainerOptions& options);

/// Loads the data a config names (generated or files) and prepares it (split, normaliser).
PreparedData load_training_data(const RunConfig& config);

/// The learning rate at a step (warm-up, then cosine / step / constant).
double learning_rate(const OptimConfig& optim, int64_t step, int64_t total_steps);

/// Writes the config, the git revision, the seed, the environment and the skipped clip files
/// (PreparedData::skipped_files) into a run directory.
void write_run_metadata(const std::string& run_dir, const RunConfig& config,
                        const std::vector<std::string>& skipped_files = {});

}  // namespace aislib::train

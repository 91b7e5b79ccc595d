#pragma once
// Training data: prepared clips (schema, normalisation, split) and the background pipeline that
// keeps the next batches ready. Every batch is a pure function of (seed, step), so the data order
// is the same whatever the thread timing, and a resumed run sees the batches it would have seen.

#include <torch/types.h>

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "aislib/rig/clip.h"
#include "aislib/rig/mirror.h"
#include "aislib/rig/masking.h"
#include "aislib/schedules/schedule.h"

namespace aislib::train {

/// Clips ready for training: one shared rig, statistics fitted on the training clips.
struct PreparedData {
  rig::RigSchema schema;
  rig::Normalizer normalizer;
  std::vector<rig::Clip> clips;
  std::vector<int> train, val, test;  ///< clip indices
  /// "file:line: cause" of every file that data.on_bad_file: skip left out (meta.json).
  std::vector<std::string> skipped_files;
  /// Window frame at which window_pose and training_windows turn the root to face +X
  /// (rig::face_root_forward, data.facing_frame); -1 leaves the windows as they are.
  int64_t facing_frame = -1;
};

/// Splits clips (test by pattern or fraction, then validation from the training clips) and fits
/// the normaliser on root-relative training windows. All clips must share one schema.
/// `val_group` (a regular expression, data.val_group) makes validation hold out whole groups:
/// clips whose names give the same match (its first capture group, if any) share a group.
PreparedData prepare_data(std::vector<rig::Clip> clips, double test_fraction,
                          const std::string& test_pattern, double val_fraction, uint64_t split_seed,
                          int64_t window, const std::string& val_group = "");

/// The group of a clip name under data.val_group: the regex's first capture group, else its
/// whole match; the name itself when the regex does not match it or is empty.
std::string clip_group(const std::string& name, const std::string& val_group);

/// The root-relative, unnormalised training windows the normaliser is fitted on: `window`
/// frames (the clip if shorter) every window/2 frames of every training clip.
std::vector<torch::Tensor> training_windows(const PreparedData& data, int64_t window);

/// Appends the left/right mirror (rig::mirror_clip) of every training clip to the training set
/// and refits the normaliser on them all. Validation and test clips stay as they are.
void add_mirrored_training_clips(PreparedData& data, const rig::MirrorOptions& options, int64_t window);

/// Sets data.facing_frame (-1: off) and, when it changes, refits the normaliser on the training
/// windows as they now are.
/// Throws DataError when the rig's root has no rotation.
void set_facing_frame(PreparedData& data, int64_t frame, int64_t window);

struct DataConfig;
/// The production-style synthetic clips a data config asks for (data.source = generated).
std::vector<rig::Clip> generate_training_clips(const DataConfig& config);

/// Frames [start, start+length) of a clip, root-relative to the window's first frame, turned to
/// face +X at data.facing_frame when it is set, and normalised: [length, D] float32.
torch::Tensor window_pose(const PreparedData& data, int clip, int64_t start, int64_t length);

/// The clip's production keys inside [start, start+length), shifted to window frames.
std::vector<int64_t> window_production_keys(const rig::Clip& clip, int64_t start, int64_t length);

/// The schedule's keyposes of one window: `pose` is its window_pose(); the clip's production keys,
/// when it has some, are shifted to window frames for the `production` schedule (a window with none
/// inside gets its two ends, as every schedule's keyposes include them). A schedule that
/// truncates (Schedule::truncates) also cuts `pose` after its last keypose.
std::vector<int64_t> window_keys(const schedules::Schedule& schedule, const rig::Clip& clip,
                                 int64_t start, torch::Tensor& pose, schedules::Rng& rng);

struct Batch {
  int64_t step = 0;
  rig::MaskedBatch masked;
  torch::Tensor target;       ///< [B, N, D] ground truth (normalised)
  std::vector<int> clips;     ///< clip index per sequence
  std::vector<int64_t> starts;
};

/// Pads [L_b, D] sequences and their keyposes into one MaskedBatch.
Batch collate(const std::vector<torch::Tensor>& poses, const std::vector<std::vector<int64_t>>& keys);

/// Batch `step`: windows drawn uniformly over all training windows of `window` frames (a clip
/// shorter than the window gives one padded sequence), keyposes from `schedule`; the RNG is seeded
/// from (seed, step) only. Window b's keyposes draw from their own RNG (seeded from (seed, step,
/// b)), so windows [shard_begin, shard_end) of the batch (shard_end < 0: batch_size) are the
/// same rows whether the batch is made whole or in shards (distributed training).
Batch make_training_batch(const PreparedData& data, const schedules::Schedule& schedule,
                          int64_t step, uint64_t seed, int64_t batch_size, int64_t window,
                          int64_t shard_begin = 0, int64_t shard_end = -1);

struct PipelineOptions {
  int64_t batch_size = 16;
  int64_t window = 64;
  uint64_t seed = 0;
  int64_t workers = 2;
  int64_t prefetch = 4;
  int64_t first_step = 0;
  int64_t last_step = 0;  ///< exclusive
  /// Windows [shard_begin, shard_end) of each global batch of batch_size (shard_end < 0: all).
  int64_t shard_begin = 0;
  int64_t shard_end = -1;
};

/// Background workers that prepare batches first_step, first_step+1, ... ahead of the trainer.
class BatchPipeline {
 public:
  BatchPipeline(const PreparedData& data, schedules::SchedulePtr schedule, PipelineOptions options);
  ~BatchPipeline();
  BatchPipeline(const BatchPipeline&) = delete;
  BatchPipeline& operator=(const BatchPipeline&) = delete;

  /// The batch of the next step, in order; blocks until it is ready. Rethrows a worker's error.
  Batch next();
  /// Total seconds next() spent waiting for data.
  double wait_seconds() const { return wait_seconds_; }

 private:
  void work(int64_t worker);
  const PreparedData& data_;
  schedules::SchedulePtr schedule_;
  PipelineOptions options_;
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::map<int64_t, Batch> done_;
  std::exception_ptr error_;
  int64_t next_step_;
  bool stop_ = false;
  double wait_seconds_ = 0;
  std::vector<std::thread> threads_;
};

}  // namespace aislib::train

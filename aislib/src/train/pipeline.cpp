#include "aislib/train/pipeline.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <regex>
#include <stdexcept>
#include <string>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/data/dataset.h"
#include "aislib/rig/facing.h"
#include "aislib/schedules/rng.h"

namespace aislib::train {

namespace {

/// Warns about the slots the normaliser found constant, naming them (first 20).
void warn_constant_slots(const PreparedData& data) {
  const auto& constant = data.normalizer.constant_slots();
  if (constant.empty()) return;
  const auto names = data.schema.attribute_names(constant);
  constexpr size_t kListed = 20;
  std::string list;
  for (size_t i = 0; i < std::min(names.size(), kListed); ++i) list += (i ? ", " : "") + names[i];
  if (names.size() > kListed) list += fmt::format(" and {} more", names.size() - kListed);
  core::log_warn(
      "{} of the rig's {} pose slots are constant or nearly so in the training clips (std below "
      "the floor of their kind, docs/data.md): {}; the model predicts them by interpolation "
      "between the keyposes alone",
      constant.size(), data.schema.pose_dim(), list);
}

}  // namespace

namespace {

/// data.val_group compiled once; empty when unset.
std::optional<std::regex> compile_val_group(const std::string& val_group) {
  if (val_group.empty()) return std::nullopt;
  try {
    return std::regex(val_group, std::regex::ECMAScript);
  } catch (const std::regex_error& e) {
    throw core::Error(core::ErrorClass::kConfig,
                      "val_group '" + val_group + "' is not a regular expression: " + e.what());
  }
}

std::string group_of(const std::string& name, const std::optional<std::regex>& pattern) {
  std::smatch match;
  if (!pattern || !std::regex_search(name, match, *pattern)) return name;
  return match.size() > 1 && match[1].matched ? match[1].str() : match[0].str();
}

}  // namespace

std::string clip_group(const std::string& name, const std::string& val_group) {
  return group_of(name, compile_val_group(val_group));
}

PreparedData prepare_data(std::vector<rig::Clip> clips, double test_fraction,
                          const std::string& test_pattern, double val_fraction, uint64_t split_seed,
                          int64_t window, const std::string& val_group) {
  if (clips.empty()) throw core::DataError("no clips to train on");
  for (const auto& c : clips) {
    if (c.num_frames() < 2) {
      throw core::DataError(
          "clip '" + c.name + "'" + (c.source.empty() ? "" : " (" + c.source + ")") + " has " +
          std::to_string(c.num_frames()) + (c.num_frames() == 1 ? " frame" : " frames") +
          ": shorter than the shortest window (2 frames, a keypose at each end)");
    }
    if (!(c.schema == clips[0].schema)) {
      throw core::DataError("clip '" + c.name + "' has another rig than '" + clips[0].name +
                            "': " + c.schema.difference(clips[0].schema));
    }
  }
  PreparedData out;
  out.schema = clips[0].schema;
  auto split = test_pattern.empty() ? data::split_by_fraction(clips, test_fraction, split_seed)
                                    : data::split_by_pattern(clips, test_pattern);
  out.test = split.test;
  // Validation clips come out of the training clips, by the same deterministic hash split, of
  // their groups (each clip is its own group unless val_group is set).
  const auto pattern = compile_val_group(val_group);
  std::vector<size_t> group_index;  // per training clip, its group in group_view
  std::vector<rig::Clip> group_view;
  for (int i : split.train) {
    const auto group = group_of(clips[i].name, pattern);
    auto it = std::find_if(group_view.begin(), group_view.end(),
                           [&](const rig::Clip& g) { return g.name == group; });
    if (it == group_view.end()) {
      rig::Clip named;  // the split hashes names only
      named.name = group;
      it = group_view.insert(group_view.end(), std::move(named));
    }
    group_index.push_back(static_cast<size_t>(it - group_view.begin()));
  }
  std::vector<bool> held(group_view.size(), false);
  for (int g : data::split_by_fraction(group_view, val_fraction, split_seed + 1).test) held[g] = true;
  for (size_t k = 0; k < split.train.size(); ++k) {
    (held[group_index[k]] ? out.val : out.train).push_back(split.train[k]);
  }
  if (out.train.empty()) throw core::DataError("the split leaves no training clips");
  if (out.val.empty()) out.val = out.train;  // tiny datasets: validate on training clips

  out.clips = std::move(clips);
  out.normalizer = rig::Normalizer::fit(training_windows(out, window), out.schema);
  warn_constant_slots(out);
  return out;
}

namespace {

/// Frames [start, start+length) of a clip as the model sees them before normalisation:
/// root-relative, turned to face +X at data.facing_frame when it is set.
torch::Tensor relative_window(const PreparedData& data, int clip, int64_t start, int64_t length) {
  const auto& c = data.clips.at(static_cast<size_t>(clip));
  auto p = rig::make_root_relative(c.pose.narrow(0, start, length), c.schema, c.root_controller);
  if (data.facing_frame >= 0) p = rig::face_root_forward(p, c.schema, c.root_controller, data.facing_frame);
  return p;
}

/// Refits the normaliser on the training windows; warns when that changes the constant slots.
void refit_normalizer(PreparedData& data, int64_t window) {
  const auto constant = data.normalizer.constant_slots();
  data.normalizer = rig::Normalizer::fit(training_windows(data, window), data.schema);
  if (data.normalizer.constant_slots() != constant) warn_constant_slots(data);
}

}  // namespace

std::vector<torch::Tensor> training_windows(const PreparedData& data, int64_t window) {
  std::vector<torch::Tensor> windows;
  for (int i : data.train) {
    const auto& c = data.clips[i];
    const int64_t n = c.num_frames();
    const int64_t len = std::min(window, n);
    for (int64_t s = 0; s + len <= n; s += std::max<int64_t>(1, len / 2)) {
      windows.push_back(relative_window(data, i, s, len));
    }
  }
  return windows;
}


void add_mirrored_training_clips(PreparedData& data, const rig::MirrorOptions& options, int64_t window) {
  const auto train = data.train;
  for (int i : train) {
    data.clips.push_back(rig::mirror_clip(data.clips[i], options));
    data.train.push_back(static_cast<int>(data.clips.size()) - 1);
  }
  refit_normalizer(data, window);
}

void set_facing_frame(PreparedData& data, int64_t frame, int64_t window) {
  if (frame < 0) frame = -1;
  if (frame == data.facing_frame) return;
  data.facing_frame = frame;
  refit_normalizer(data, window);  // also when turning it off: the statistics were of turned windows
}

torch::Tensor window_pose(const PreparedData& data, int clip, int64_t start, int64_t length) {
  return data.normalizer.normalise(relative_window(data, clip, start, length)).contiguous();
}

std::vector<int64_t> window_production_keys(const rig::Clip& clip, int64_t start, int64_t length) {
  std::vector<int64_t> keys;
  for (int64_t k : clip.production_keys) {
    if (k >= start && k < start + length) keys.push_back(k - start);
  }
  return keys;
}

std::vector<int64_t> window_keys(const schedules::Schedule& schedule, const rig::Clip& clip,
                                 int64_t start, torch::Tensor& pose, schedules::Rng& rng) {
  schedules::ScheduleInput input;
  input.pose = pose;
  rig::Clip view;
  if (!clip.production_keys.empty()) {
    view.name = clip.name;
    view.pose = pose;
    view.production_keys = window_production_keys(clip, start, pose.size(0));
    // A window that falls between two of the animator's keys has only its ends as keyposes.
    if (view.production_keys.empty()) view.production_keys = {0};
    input.clip = &view;
  }
  auto keys = schedule.select(input, rng);
  if (schedule.truncates() && !keys.empty() && keys.back() + 1 < pose.size(0)) pose = pose.narrow(0, 0, keys.back() + 1);
  return keys;
}

Batch collate(const std::vector<torch::Tensor>& poses,
              const std::vector<std::vector<int64_t>>& keys) {
  const int64_t B = static_cast<int64_t>(poses.size());
  int64_t N = 0;
  for (const auto& p : poses) N = std::max(N, p.size(0));
  const int64_t D = poses.at(0).size(1);
  auto target = torch::zeros({B, N, D});
  auto keymask = torch::zeros({B, N}, torch::kBool);
  std::vector<int64_t> lengths(B);
  auto km = keymask.accessor<bool, 2>();
  for (int64_t b = 0; b < B; ++b) {
    lengths[b] = poses[b].size(0);
    target[b].narrow(0, 0, lengths[b]).copy_(poses[b]);
    for (int64_t k : keys[b]) km[b][k] = true;
  }
  Batch out;
  out.target = target;
  out.masked = rig::make_masked_batch(target, keymask, torch::tensor(lengths, torch::kLong));
  return out;
}

Batch make_training_batch(const PreparedData& data, const schedules::Schedule& schedule,
                          int64_t step, uint64_t seed, int64_t batch_size, int64_t window,
                          int64_t shard_begin, int64_t shard_end) {
  if (shard_end < 0) shard_end = batch_size;
  if (shard_begin < 0 || shard_begin >= shard_end || shard_end > batch_size) {
    throw std::invalid_argument("make_training_batch: shard [" + std::to_string(shard_begin) +
                                ", " + std::to_string(shard_end) +
                                ") is not a non-empty part of [0, " + std::to_string(batch_size) +
                                ")");
  }
  const uint64_t batch_seed = schedules::derive_seed(seed, static_cast<uint64_t>(step));
  schedules::Rng rng(batch_seed);
  // Windows are drawn uniformly over every possible (clip, start) of the training clips.
  std::vector<int64_t> counts;
  int64_t total = 0;
  for (int i : data.train) {
    const int64_t n = data.clips[i].num_frames();
    total += std::max<int64_t>(1, n - window + 1);
    counts.push_back(total);
  }
  // Every window's position is drawn (cheap) so that a shard's rows are the whole batch's rows.
  std::vector<int64_t> draws(batch_size);
  for (auto& r : draws) r = schedules::uniform_int(rng, 0, total - 1);
  std::vector<torch::Tensor> poses;
  std::vector<std::vector<int64_t>> keys;
  Batch out;
  for (int64_t b = shard_begin; b < shard_end; ++b) {
    const int64_t r = draws[b];
    const size_t j = std::upper_bound(counts.begin(), counts.end(), r) - counts.begin();
    const int clip = data.train[j];
    const auto& c = data.clips[clip];
    const int64_t length = std::min(window, c.num_frames());
    const int64_t start = r - (j == 0 ? 0 : counts[j - 1]);
    auto pose = window_pose(data, clip, start, length);
    schedules::Rng key_rng(schedules::derive_seed(batch_seed, static_cast<uint64_t>(b) + 1));
    keys.push_back(window_keys(schedule, c, start, pose, key_rng));
    poses.push_back(pose);
    out.clips.push_back(clip);
    out.starts.push_back(start);
  }
  Batch collated = collate(poses, keys);
  collated.step = step;
  collated.clips = std::move(out.clips);
  collated.starts = std::move(out.starts);
  return collated;
}

BatchPipeline::BatchPipeline(const PreparedData& data, schedules::SchedulePtr schedule,
                             PipelineOptions options)
    : data_(data),
      schedule_(std::move(schedule)),
      options_(options),
      next_step_(options.first_step) {
  // With no worker, next() would wait for ever.
  if (options_.workers < 1) {
    throw std::invalid_argument("BatchPipeline: workers must be >= 1, got " +
                                std::to_string(options_.workers));
  }
  for (int64_t w = 0; w < options_.workers; ++w) threads_.emplace_back([this, w] { work(w); });
}

BatchPipeline::~BatchPipeline() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  space_.notify_all();
  ready_.notify_all();
  for (auto& t : threads_) t.join();
}

void BatchPipeline::work(int64_t worker) {
  // Worker w prepares steps first + w, first + w + W, ...; prefetch bounds how far ahead.
  for (int64_t step = options_.first_step + worker; step < options_.last_step;
       step += options_.workers) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      space_.wait(lock, [&] { return stop_ || step < next_step_ + options_.prefetch; });
      if (stop_) return;
    }
    try {
      Batch b = make_training_batch(data_, *schedule_, step, options_.seed, options_.batch_size,
                                    options_.window, options_.shard_begin, options_.shard_end);
      std::lock_guard<std::mutex> lock(mutex_);
      done_.emplace(step, std::move(b));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
    ready_.notify_all();
  }
}

Batch BatchPipeline::next() {
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  if (next_step_ >= options_.last_step) throw std::out_of_range("the pipeline has no more steps");
  ready_.wait(lock, [&] { return error_ || done_.count(next_step_) > 0; });
  if (error_) std::rethrow_exception(error_);
  Batch b = std::move(done_.at(next_step_));
  done_.erase(next_step_);
  ++next_step_;
  lock.unlock();
  space_.notify_all();
  wait_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return b;
}

}  // namespace aislib::train

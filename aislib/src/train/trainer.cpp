#include "aislib/train/trainer.h"

#include <fmt/format.h>
#include <torch/torch.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/lock.h"
#include "aislib/core/logging.h"
#include "aislib/core/provenance.h"
#include "aislib/core/progress.h"
#include "aislib/core/threads.h"
#include "aislib/data/dataset.h"
#include "aislib/eval/lafan1.h"
#include "aislib/eval/metrics.h"
#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/precision.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/schedules/registry.h"
#include "aislib/train/distributed.h"
#include "aislib/train/fk_loss.h"
#include "aislib/train/loss.h"
#include "aislib/train/optimizer.h"

namespace fs = std::filesystem;

namespace aislib::train {
namespace {

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

/// Installs SIGINT/SIGTERM handlers for the lifetime of a training run.
class SignalScope {
 public:
  SignalScope() {
    g_signal.store(0);
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalScope() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ = {};
  struct sigaction old_term_ = {};
};

std::string step_dir_name(int64_t step) { return fmt::format("checkpoints/step_{:08d}", step); }

/// Windows of the validation clips with one schedule's keyposes (fixed seed), collated once.
std::vector<Batch> validation_batches(const RunConfig& config, const PreparedData& data,
                                      const schedules::Schedule& schedule, uint64_t salt) {
  schedules::Rng rng(schedules::derive_seed(config.eval.seed, salt));
  std::vector<Batch> out;
  std::vector<torch::Tensor> poses;
  std::vector<std::vector<int64_t>> keys;
  auto flush = [&] {
    if (poses.empty()) return;
    out.push_back(collate(poses, keys));
    poses.clear();
    keys.clear();
  };
  const int64_t L = config.data.eval_window;
  for (int clip : data.val) {
    const auto& c = data.clips[clip];
    const int64_t n = c.num_frames();
    for (int64_t s = 0; s == 0 || s + L <= n; s += config.data.eval_stride) {
      const int64_t len = std::min(L, n - s);
      if (len < 2) break;
      auto pose = window_pose(data, clip, s, len);
      keys.push_back(window_keys(schedule, c, s, pose, rng));
      poses.push_back(pose);
      if (static_cast<int64_t>(poses.size()) == config.eval.batch_size) flush();
      if (len < L) break;
    }
  }
  flush();
  return out;
}

/// One validation set: its name ("" for the training schedule's) and its batches.
struct ValidationSet {
  std::string name;
  std::vector<Batch> batches;
};

/// What train.val_metric validates on. stl1: the training schedule's non-augmented keyposes.
/// keyframe_sets: the test's keyframe sets (eval.sets among algo, rand, prod) on the validation
/// windows, so that models trained on different schedules are validated (and tuned) on the same
/// keys: DBA with the run's DBA options, random at eval.rand_ratio, the production keys (left out
/// when a validation clip has none).
std::vector<ValidationSet> validation_sets(const RunConfig& config, const PreparedData& data) {
  std::vector<ValidationSet> out;
  if (config.train.val_metric == "stl1") {
    auto options = config.schedule;
    options.augmentation = 0;
    out.push_back({"", validation_batches(config, data, *schedules::make_schedule(options), 7)});
    return out;
  }
  if (config.train.val_metric != "keyframe_sets") return out;
  for (const auto& name : config.eval.sets) {
    if (name == "lafan1") continue;
    schedules::EvalSetOptions options;
    options.dba = config.schedule.dba;
    options.ratio = config.eval.rand_ratio;
    const auto kind = schedules::parse_eval_set_kind(name);
    if (kind == schedules::EvalSetKind::kProd &&
        std::any_of(data.val.begin(), data.val.end(), [&](int c) { return data.clips[c].production_keys.empty(); })) {
      core::log_warn("train.val_metric keyframe_sets: some validation clips have no production keys, the prod set is left out");
      continue;
    }
    out.push_back({name, validation_batches(config, data, *schedules::eval_set_schedule(kind, options), 7 + out.size())});
  }
  if (out.empty()) {
    throw core::Error(core::ErrorClass::kConfig,
                      "train.val_metric: keyframe_sets needs one of algo, rand, prod in eval.sets");
  }
  return out;
}

double validate(models::ModelImpl& model, const std::vector<Batch>& batches) {
  torch::NoGradGuard no_grad;
  const bool was_training = model.is_training();
  model.eval();
  double total = 0;
  int64_t count = 0;
  for (const auto& b : batches) {
    auto out = model.forward(b.masked);
    auto s = eval::stl1(out.p_pred, b.target, b.masked.keymask, b.masked.lengths);
    total += s.sum().item<double>();
    count += s.size(0);
  }
  model.train(was_training);
  return count ? total / static_cast<double>(count) : 0.0;
}

/// The mean of the sets' mean STL1 (each set weighs the same); `per_set` gets each named set's as
/// val_<set> (keyframe_sets; the training schedule's set has no name).
double validate_sets(models::ModelImpl& model, const std::vector<ValidationSet>& sets, nlohmann::json& per_set) {
  double total = 0;
  for (const auto& set : sets) {
    const double v = validate(model, set.batches);
    if (!set.name.empty()) per_set["val_" + set.name] = v;
    total += v;
  }
  return sets.empty() ? 0.0 : total / static_cast<double>(sets.size());
}

/// Validation by the LaFAN1 protocol (train.val_metric = lafan1_l2p): statistics from the training
/// clips' files, windows from the validation clips' files (held out of the training subjects).
std::optional<eval::Lafan1Benchmark> lafan1_validation(const RunConfig& config, const PreparedData& data) {
  if (config.train.val_metric != "lafan1_l2p") return std::nullopt;
  auto files_of = [&](const std::vector<int>& clips) {
    std::vector<std::string> files;
    for (int i : clips) {
      const auto& source = data.clips[i].source;
      if (source.empty()) {
        throw core::Error(core::ErrorClass::kConfig,
                          "train.val_metric: lafan1_l2p needs clips read from LaFAN1 BVH files (data.source: files)");
      }
      if (std::find(files.begin(), files.end(), source) == files.end()) files.push_back(source);
    }
    return files;
  };
  return eval::load_lafan1(files_of(data.train), files_of(data.val));
}

/// The LaFAN1 L2P of the validation clips averaged over the gaps; `per_gap` gets each gap's.
double validate_lafan1(models::ModelImpl& model, const eval::Lafan1Benchmark& bench, const PreparedData& data,
                       nlohmann::json& per_gap) {
  const bool was_training = model.is_training();
  model.eval();
  eval::Predictor predictor = [&model](const rig::MaskedBatch& batch, const rig::RigSchema&) {
    torch::NoGradGuard no_grad;
    return model.forward(batch).p_pred;
  };
  double total = 0;
  const auto results = eval::evaluate_lafan1(bench, eval::lafan1_from_predictor(predictor, data.schema, data.normalizer));
  for (const auto& r : results) {
    total += r.l2p;
    per_gap["val_lafan1_l2p_gap" + std::to_string(r.gap)] = r.l2p;
  }
  model.train(was_training);
  return results.empty() ? 0.0 : total / static_cast<double>(results.size());
}

/// The forward-kinematics position loss of a run (train.fk_loss_weight > 0): the skeleton of the
/// first training clip (as the benchmark uses the first window's offsets for every window) and
/// the per-coordinate position std of up to 512 training windows.
struct FkTerm {
  FkLayout layout;
  torch::Tensor position_std;
};

std::optional<FkTerm> fk_term(const RunConfig& config, const PreparedData& data) {
  if (config.train.fk_loss_weight <= 0) return std::nullopt;
  const auto& first = data.clips.at(data.train.front());
  if (!first.skeleton) {
    throw core::Error(core::ErrorClass::kConfig,
                      "train.fk_loss_weight > 0 needs skeleton clips (BVH); '" + first.name + "' has no skeleton");
  }
  FkTerm term{FkLayout::from(*first.skeleton, data.schema), {}};
  auto windows = training_windows(data, config.data.window);
  std::vector<torch::Tensor> sample;
  const size_t stride = std::max<size_t>(1, windows.size() / 512);
  for (size_t i = 0; i < windows.size(); i += stride) sample.push_back(windows[i]);
  term.position_std = fk_position_std(sample, term.layout);
  return term;
}

struct TrainingState {
  int64_t step = 0;
  double best_val = std::numeric_limits<double>::infinity();
  int64_t bad_validations = 0;
};

std::string save_state_bytes(torch::optim::Optimizer& optimizer, const train::PoseLossImpl& loss,
                             const TrainingState& st) {
  torch::serialize::OutputArchive archive;
  optimizer.save(archive);
  if (loss.sigma.defined()) archive.write("aislib_loss_sigma", loss.sigma.detach());
  archive.write("aislib_step", torch::tensor(st.step, torch::kLong));
  archive.write("aislib_best_val", torch::tensor(st.best_val, torch::kDouble));
  archive.write("aislib_bad_validations", torch::tensor(st.bad_validations, torch::kLong));
  std::ostringstream os;
  archive.save_to(os);
  return os.str();
}

TrainingState load_state(const std::string& path, torch::optim::Optimizer& optimizer,
                         train::PoseLossImpl& loss) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw models::CheckpointError("cannot read training state '" + path +
                                  "': " + e.what_without_backtrace());
  }
  optimizer.load(archive);
  TrainingState st;
  // A fresh tensor per key: read() into a defined tensor copies into it instead of replacing it.
  auto read = [&](const char* key) {
    torch::Tensor t;
    archive.read(key, t);
    return t;
  };
  if (loss.sigma.defined()) {
    torch::NoGradGuard g;
    loss.sigma.copy_(read("aislib_loss_sigma"));
  }
  st.step = read("aislib_step").item<int64_t>();
  st.best_val = read("aislib_best_val").item<double>();
  st.bad_validations = read("aislib_bad_validations").item<int64_t>();
  return st;
}

std::string state_checksum(const std::string& bytes) {
  return fmt::format("{:016x}\n", models::fnv1a64(bytes.data(), bytes.size()));
}

/// state.pt (torch's archive) has no checksum of its own: state.pt.fnv1a64 beside it holds one.
/// (Not inside model.ckpt: state.pt's bytes are not reproducible between a resumed and an
/// uninterrupted run, and model.ckpt's must be.) Resuming from a damaged state would continue
/// from the wrong optimizer state: refuse, naming the file.
void verify_state_checksum(const std::string& checkpoint_dir) {
  const std::string path = checkpoint_dir + "/state.pt";
  if (!fs::exists(path + ".fnv1a64")) return;  // saved before checksums
  if (state_checksum(core::read_text_file(path)) != core::read_text_file(path + ".fnv1a64")) {
    throw models::CheckpointError("training state " + path +
                                  ": checksum mismatch: the file is corrupt");
  }
}

void append_jsonl(const std::string& path, const nlohmann::json& record) {
  std::ofstream out(path, std::ios::app);
  out << record.dump() << "\n";
  out.flush();
  if (!out) throw core::IoError("cannot append to '" + path + "'");
}

/// Keeps the records of steps <= step (a resumed run rewrites what came after).
void truncate_jsonl(const std::string& path, int64_t step) {
  if (!fs::exists(path)) return;
  std::ifstream in(path);
  std::string line, kept;
  while (std::getline(in, line)) {
    try {
      auto j = nlohmann::json::parse(line);
      if (j.value("step", int64_t{0}) <= step) kept += line + "\n";
    } catch (const nlohmann::json::exception&) {
      // A torn last line of a killed run.
    }
  }
  core::write_file_atomic(path, kept);
}

void set_lr(torch::optim::Optimizer& optimizer, double lr) {
  for (auto& g : optimizer.param_groups()) g.options().set_lr(lr);
}

std::string batch_clip_names(const PreparedData& data, const Batch& b) {
  std::string out;
  for (size_t i = 0; i < b.clips.size(); ++i) {
    out +=
        (out.empty() ? "" : ", ") + data.clips[b.clips[i]].name + "@" + std::to_string(b.starts[i]);
  }
  return out;
}

}  // namespace

double learning_rate(const OptimConfig& o, int64_t step, int64_t total) {
  if (o.warmup_steps > 0 && step < o.warmup_steps) {
    return o.lr * static_cast<double>(step + 1) / static_cast<double>(o.warmup_steps);
  }
  if (o.lr_schedule == "constant") return o.lr;
  if (o.lr_schedule == "step")
    return o.lr * std::pow(o.step_gamma, static_cast<double>(step / o.step_every));
  const double span = std::max<double>(1.0, static_cast<double>(total - o.warmup_steps));
  const double progress = std::clamp(static_cast<double>(step - o.warmup_steps) / span, 0.0, 1.0);
  const double min_lr = o.lr * o.min_lr_ratio;
  return min_lr + 0.5 * (o.lr - min_lr) * (1.0 + std::cos(M_PI * progress));
}

void write_run_metadata(const std::string& run_dir, const RunConfig& config,
                        const std::vector<std::string>& skipped_files) {
  fs::create_directories(run_dir);
  const auto resolved = to_json(config);
  core::write_file_atomic(run_dir + "/config.json", resolved.dump(2) + "\n");
  auto doc = config::Document::from_string(resolved.dump(), "config.json");
  core::write_file_atomic(run_dir + "/config.yaml", doc.dump() + "\n");
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  nlohmann::json meta = {
      {"git_revision", core::git_revision()},
      {"seed", config.train.seed},
      {"torch_version",
       fmt::format("{}.{}.{}", TORCH_VERSION_MAJOR, TORCH_VERSION_MINOR, TORCH_VERSION_PATCH)},
      {"threads", torch::get_num_threads()},
      {"precision", models::precision_name(models::gemm_precision())},
      {"hardware_concurrency", std::thread::hardware_concurrency()},
      {"host", host},
      {"started", static_cast<int64_t>(std::chrono::duration_cast<std::chrono::seconds>(
                                           std::chrono::system_clock::now().time_since_epoch())
                                           .count())},
      {"skipped_files", skipped_files.size()},
      {"skipped", skipped_files}};
  core::write_file_atomic(run_dir + "/meta.json", meta.dump(2) + "\n");
}

TrainResult train(const RunConfig& config, const PreparedData& data,
                  const TrainerOptions& options) {
  const auto& tc = config.train;
  if (options.run_dir.empty()) throw std::invalid_argument("TrainerOptions::run_dir is empty");
  const std::string dir = options.run_dir;
  fs::create_directories(dir + "/checkpoints");
  // A second process on this run directory refuses; data-parallel ranks share rank 0's lock.
  ProcessGroup* group = current_process_group();
  const bool writer = group == nullptr || group->is_writer();
  std::optional<core::RunLock> run_lock;
  if (writer) run_lock.emplace(dir);
  core::use_threads(static_cast<int>(tc.threads));
  // Training, validation and checkpoints all run in the resolved precision (meta.json says which).
  const models::PrecisionGuard precision(
      models::resolve_precision(tc.precision));

  torch::manual_seed(tc.seed);
  auto model = models::build_model(config.model, data.schema, &data.normalizer);
  train::PoseLoss loss(
      train::pose_loss_options(data.schema.pose_dim(), tc.loss, tc.loss_frames, tc.loss_reduction));
  auto optimizer = make_optimizer(tc.optim, *model, *loss);
  // Data-parallel (distributed.h): every rank starts from rank 0's weights; only rank 0 writes.
  if (group != nullptr) group->broadcast(model->parameters());

  TrainingState st;
  std::string result_last;  // the last good checkpoint, for a NaN report after a resume
  const std::string last_link = dir + "/last";
  const std::string metrics_path = dir + "/metrics.jsonl";
  if (options.resume && fs::exists(last_link)) {
    const std::string last = (fs::path(dir) / fs::read_symlink(last_link)).string();
    models::load_weights(last + "/model.ckpt", *model);
    verify_state_checksum(last);
    st = load_state(last + "/state.pt", *optimizer, *loss);
    result_last = last;
    if (writer) truncate_jsonl(metrics_path, st.step);
    core::log_info("resuming {} from step {}", dir, st.step);
  } else {
    if (fs::exists(last_link)) {
      throw core::Error(
          core::ErrorClass::kUsage,
          "run directory '" + dir + "' already holds a run; pass --resume to continue it");
    }
    if (writer) fs::remove(metrics_path);
  }
  if (writer) write_run_metadata(dir, config, data.skipped_files);

  TrainResult result;
  result.step = st.step;
  result.best_val_stl1 = st.best_val;
  result.best_checkpoint = dir + "/best.ckpt";
  result.last_checkpoint = result_last;
  if (fs::exists(dir + "/done")) {
    result.finished = true;
    result.last_checkpoint = last_link;
    return result;
  }
  const auto val_lafan1 = lafan1_validation(config, data);
  const auto val = val_lafan1 ? std::vector<ValidationSet>{} : validation_sets(config, data);
  const auto fk = fk_term(config, data);
  auto schedule = schedules::make_schedule(config.schedule);

  auto save = [&](const std::string& why) {
    if (!writer) return;
    const std::string rel = step_dir_name(st.step);
    const std::string path = dir + "/" + rel;
    fs::create_directories(path);
    const std::string state = save_state_bytes(*optimizer, *loss, st);
    nlohmann::json metadata = {{"step", st.step}, {"run", config.name}, {"reason", why}};
    try {
      models::save_checkpoint(path + "/model.ckpt", *model, config.model, data.schema,
                              &data.normalizer, metadata);
      core::write_file_atomic(path + "/state.pt", state);
      core::write_file_atomic(path + "/state.pt.fnv1a64", state_checksum(state));
      core::fsync_path(path);
    } catch (...) {
      // A full disk: drop the half-written step (never the one `last` points at) and keep the
      // previous checkpoint as the last good one.
      std::error_code ec;
      if (!fs::is_symlink(last_link) || fs::read_symlink(last_link).string() != rel)
        fs::remove_all(path, ec);
      throw;
    }
    // The previous checkpoint is removed only once `last` points at the new one.
    std::string previous;
    if (fs::is_symlink(last_link)) previous = fs::read_symlink(last_link).string();
    core::replace_symlink(last_link, rel);
    if (!previous.empty() && previous != rel) fs::remove_all(fs::path(dir) / previous);
    result.last_checkpoint = path;
  };

  SignalScope signals;
  PipelineOptions po;
  po.batch_size = tc.batch_size;
  po.window = config.data.window;
  po.seed = tc.seed;
  po.workers = tc.workers;
  po.prefetch = tc.prefetch;
  po.first_step = st.step;
  po.last_step = tc.steps;
  if (group != nullptr) {
    std::tie(po.shard_begin, po.shard_end) =
        shard_range(tc.batch_size, group->rank(), group->world_size());
  }
  BatchPipeline pipeline(data, schedule, po);
  core::Progress progress("train " + config.name, tc.steps, "windows", options.quiet || !writer);
  model->train();
  const auto t0 = std::chrono::steady_clock::now();
  const double wait0 = pipeline.wait_seconds();
  int64_t steps_here = 0;
  double loss_sum = 0;
  int64_t loss_count = 0;
  // One validation: the best checkpoint and early stopping. Returns true to stop early.
  auto validate_now = [&]() {
    nlohmann::json per_gap = nlohmann::json::object();
    // lafan1_l2p: each gap's L2P; keyframe_sets: each set's STL1.
    const double v =
        val_lafan1 ? validate_lafan1(*model, *val_lafan1, data, per_gap) : validate_sets(*model, val, per_gap);
    const bool improved = v < st.best_val;
    if (improved) {
      st.best_val = v;
      st.bad_validations = 0;
    } else {
      ++st.bad_validations;
    }
    nlohmann::json rec = {{"step", st.step}, {"val_" + tc.val_metric, v}, {"best_val_" + tc.val_metric, st.best_val}};
    rec.update(per_gap);
    if (writer) append_jsonl(metrics_path, rec);
    if (options.on_log && writer) options.on_log(rec);
    save("validation");
    if (improved && writer) {
      models::save_checkpoint(dir + "/best.ckpt", *model, config.model, data.schema,
                              &data.normalizer,
                              {{"step", st.step}, {"val_" + tc.val_metric, v}, {"run", config.name}});
    }
    if (tc.early_stop_patience > 0 && st.bad_validations >= tc.early_stop_patience) {
      result.stopped_early = true;
      core::log_info("early stop at step {}: no improvement in {} validations", st.step,
                     st.bad_validations);
      return true;
    }
    return false;
  };
  // The starting model is a candidate too (train.val_at_start): a head that starts at a baseline
  // then keeps it unless training beats it on validation.
  if (tc.val_at_start && st.step == 0) validate_now();
  while (st.step < tc.steps) {
    bool stop =
        g_signal.load() != 0 || (options.stop_after > 0 && steps_here >= options.stop_after);
    if (group != nullptr) stop = group->any(stop);  // all ranks stop at the same step
    if (stop) {
      save(g_signal.load() != 0 ? "signal" : "stop_after");
      result.interrupted = true;
      core::log_warn("training interrupted at step {}; checkpoint saved in {}", st.step,
                     result.last_checkpoint);
      break;
    }
    Batch batch = pipeline.next();
    const double lr = learning_rate(tc.optim, st.step, tc.steps);
    set_lr(*optimizer, lr);
    // Dropout draws from torch's generator: seed it per step so that a resumed run matches.
    torch::manual_seed(
        schedules::derive_seed(tc.seed, static_cast<uint64_t>(st.step) + (1ull << 40)));
    auto out = model->forward_train(batch.masked, batch.target);
    auto l = loss->forward(out.p_pred, batch.target, batch.masked.valid, batch.masked.keymask);
    const auto frames = loss_frame_mask(batch.masked.valid, batch.masked.keymask, loss->options.frames());
    if (fk) {
      l = l + tc.fk_loss_weight * fk_position_l1(data.normalizer.denormalise(out.p_pred),
                                                 data.normalizer.denormalise(batch.target), fk->layout,
                                                 fk->position_std, frames, loss->options.reduction());
    }
    double lv = 0;
    // Scaled to this rank's share of the global batch's frames or sequences (the identity in one
    // process).
    l = distributed_loss(l, train::loss_units(frames, loss->options.reduction()), &lv);
    if (!std::isfinite(lv)) {
      throw core::Error(
          core::ErrorClass::kData,
          fmt::format("non-finite loss ({}) at step {} on clips [{}]; last good checkpoint: {}", lv,
                      st.step, batch_clip_names(data, batch),
                      result.last_checkpoint.empty() ? "none" : result.last_checkpoint));
    }
    clear_gradients(*optimizer);
    l.backward();
    if (group != nullptr) {
      auto params = model->parameters();
      for (const auto& p : loss->parameters()) params.push_back(p);
      group->all_reduce_gradients(params);
    }
    if (tc.optim.grad_clip > 0)
      torch::nn::utils::clip_grad_norm_(model->parameters(), tc.optim.grad_clip);
    optimizer->step();
    ++st.step;
    ++steps_here;
    loss_sum += lv;
    ++loss_count;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double wps = elapsed > 0 ? static_cast<double>(steps_here * tc.batch_size) / elapsed : 0;
    if (st.step % tc.log_every == 0 || st.step == tc.steps) {
      nlohmann::json rec = {
          {"step", st.step},
          {"loss", loss_sum / loss_count},
          {"lr", lr},
          {"windows_per_s", wps},
          {"data_wait_fraction", elapsed > 0 ? (pipeline.wait_seconds() - wait0) / elapsed : 0}};
      if (writer) append_jsonl(metrics_path, rec);
      if (options.on_log && writer) options.on_log(rec);
      loss_sum = 0;
      loss_count = 0;
    }
    progress.update(st.step, fmt::format("loss {:.4f} lr {:.2e}", lv, lr),
                    static_cast<double>(steps_here * tc.batch_size));
    if ((st.step % tc.val_every == 0 || st.step == tc.steps) && validate_now()) break;
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.step = st.step;
  result.best_val_stl1 = st.best_val;
  result.windows_per_second =
      elapsed > 0 ? static_cast<double>(steps_here * tc.batch_size) / elapsed : 0;
  result.data_wait_fraction = elapsed > 0 ? (pipeline.wait_seconds() - wait0) / elapsed : 0;
  if (!result.interrupted) {
    result.finished = true;
    progress.finish(fmt::format("best val {} {:.4f}", val_metric_label(tc.val_metric), st.best_val));
    if (writer) core::write_file_atomic(dir + "/done", std::to_string(st.step) + "\n");
  }
  return result;
}

PreparedData load_training_data(const RunConfig& config) {
  std::vector<rig::Clip> clips;
  std::vector<data::BadFile> skipped;
  if (config.data.source == "files") {
    data::LoadOptions lo;
    lo.prefer = config.data.prefer;
    lo.skip_bad_files = config.data.on_bad_file == "skip";
    clips = data::load_clips(config.data.paths, lo, &skipped);
    if (!skipped.empty()) {
      core::log_warn("data.on_bad_file: skip left out {} clip file(s) (listed in meta.json)",
                     skipped.size());
    }
  } else {
    clips = generate_training_clips(config.data);
  }
  auto data = prepare_data(std::move(clips), config.data.test_fraction, config.data.test_pattern,
                           config.data.val_fraction, config.data.split_seed, config.data.window,
                           config.data.val_group);
  for (const auto& b : skipped) data.skipped_files.push_back(b.message());
  if (config.data.mirror) {
    rig::MirrorOptions mirror;
    mirror.world_axis = config.data.mirror_world_axis;
    mirror.local_axis = config.data.mirror_local_axis;
    add_mirrored_training_clips(data, mirror, config.data.window);
  }
  if (config.data.facing_frame >= 0) set_facing_frame(data, config.data.facing_frame, config.data.window);
  return data;
}

}  // namespace aislib::train

// Run configs, the learning-rate schedule, the data pipeline, and the SIGKILL/resume guarantee.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <nlohmann/json.hpp>
#include <thread>

#include "aislib/config/reader.h"
#include "aislib/core/error.h"
#include "aislib/data/dataset.h"
#include "aislib/eval/baselines.h"
#include "aislib/eval/evaluator.h"
#include "aislib/geometry/rotations.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/io/curves.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/precision.h"
#include "aislib/schedules/registry.h"
#include "aislib/train/config.h"
#include "aislib/train/experiment.h"
#include "aislib/train/optimizer.h"
#include "aislib/train/pipeline.h"
#include "aislib/train/trainer.h"
#include "support.h"
#include "support_files.h"
#include "support_curves.h"

namespace fs = std::filesystem;
using namespace aislib;

namespace {

std::string train_temp_dir(const std::string& name) {
  return testing::temp_dir("aislib_test", name);
}

using testing::run_ais;

std::string write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

/// A tiny training config on the Quaternius curves (24 clips, D = 312).
std::string tiny_config(const std::string& dir, int64_t steps) {
  return write(dir + "/tiny.yaml",
               "name: tiny\n"
               "data:\n  source: files\n  paths: [" +
                   testing::data_dir() +
                   "/quaternius]\n"
                   "  window: 24\n  eval_window: 24\n  eval_stride: 24\n  test_fraction: 0.1\n"
                   "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 16}}\n"
                   "  head: {name: ais, mlp: {depth: 2, width: 16}}\n"
                   "schedule: {name: dba, augmentation: 2}\n"
                   "train:\n  steps: " +
                   std::to_string(steps) +
                   "\n  batch_size: 4\n  val_every: 20\n  log_every: 10\n"
                   "  threads: 1\n  workers: 2\n  optim: {warmup_steps: 5}\n"
                   "eval: {sets: [algo, rand, prod], batch_size: 8}\n");
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// A small hand-keyed-like rig: a travelling root, four rotating bones and a prop bone. The
/// prop sits still in every clip but `prop_moves` ones, where it swings in x and y. Production
/// keys every 5 to 7 frames.
rig::Clip prop_clip(const std::string& name, int64_t n, uint64_t seed, bool prop_moves) {
  rig::Clip clip;
  clip.name = name;
  clip.fps = 30;
  std::vector<rig::Controller> controllers{
      {"root", {{"translate", rig::AttributeKind::kTranslation}}}};
  for (const char* bone : {"spine", "arm", "head", "leg"}) {
    controllers.push_back({bone, {{"rotate", rig::AttributeKind::kRotation}}});
  }
  controllers.push_back({"prop", {{"translate", rig::AttributeKind::kTranslation}}});
  clip.schema = rig::RigSchema(controllers);
  clip.root_controller = 0;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto t = torch::arange(n, torch::kDouble);
  auto pose = torch::zeros({n, clip.schema.pose_dim()}, torch::kDouble);
  pose.select(1, 0).copy_((0.03 + 0.02 * u(rng)) * t);
  pose.select(1, 1).copy_(1 + 0.2 * torch::sin(t / (4 + 2 * u(rng))));
  pose.select(1, 2).copy_(0.3 * torch::sin(t / (8 + 4 * u(rng))));
  for (int c = 1; c <= 4; ++c) {
    auto angle = (0.4 + 0.4 * u(rng)) * torch::sin(t / (5 + 5 * u(rng)) + 6.3 * u(rng));
    auto axis = torch::tensor({u(rng) - 0.5, u(rng) - 0.5, u(rng) + 0.5}, torch::kDouble);
    axis = axis / axis.norm();
    auto q = torch::cat({torch::cos(angle / 2).unsqueeze(1),
                         torch::sin(angle / 2).unsqueeze(1) * axis.unsqueeze(0)},
                        1);
    pose.narrow(1, clip.schema.slice(clip.schema.controllers()[c].name, "rotate").offset, 6)
        .copy_(geometry::quat_to_sixd(q));
  }
  const int prop = clip.schema.slice("prop", "translate").offset;
  pose.select(1, prop).fill_(0.2);
  pose.select(1, prop + 1).fill_(1.0);
  if (prop_moves) {
    pose.select(1, prop).add_(0.3 * torch::sin(t / 8));
    pose.select(1, prop + 1).add_(0.2 * (1 - torch::cos(t / 10)));
  }
  clip.pose = pose.to(torch::kFloat);
  clip.discrete = torch::zeros({n, 0}, torch::kLong);
  for (int64_t k = 0; k < n - 1; k += 5 + static_cast<int64_t>(rng() % 3)) {
    clip.production_keys.push_back(k);
  }
  clip.production_keys.push_back(n - 1);
  return clip;
}

}  // namespace

TEST_CASE(
    "a controller constant in training and moving at test: bounded scores, AIS-BiLSTM "
    "within 2x of SLERP, and a warning naming it",
    "[train]") {
  std::vector<rig::Clip> clips;
  for (int i = 0; i < 8; ++i) clips.push_back(prop_clip("clip" + std::to_string(i), 90, i, false));
  clips.push_back(prop_clip("held_out", 90, 99, true));
  train::PreparedData data;
  std::string log;
  {
    testing::ScopedLogLevel warn(core::LogLevel::kWarn);
    testing::StderrCapture capture;
    data = train::prepare_data(std::move(clips), 0.0, "held", 0.2, 0, 32);
    log = capture.text();
  }
  REQUIRE(data.test.size() == 1);
  const int prop = data.schema.slice("prop", "translate").offset;
  CHECK(data.normalizer.constant_slots() == std::vector<int64_t>{prop, prop + 1, prop + 2});
  INFO("log: " << log);
  CHECK(log.find("constant or nearly so in the training clips") != std::string::npos);
  CHECK(log.find(": prop.translate;") != std::string::npos);

  const auto dir = train_temp_dir("constant_prop");
  auto doc = config::Document::from_string(
      "name: prop\n"
      "data: {window: 32, eval_window: 32, eval_stride: 32}\n"
      "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 16}}\n"
      "  head: {name: ais, mlp: {depth: 2, width: 32}}\n"
      "schedule: {name: production}\n"
      "train: {steps: 300, batch_size: 8, val_every: 100, log_every: 100, threads: 1, workers: 1,\n"
      "        optim: {lr: 0.003, warmup_steps: 20}}\n");
  const auto config = train::read_run_config(doc);
  train::TrainerOptions options;
  options.run_dir = dir;
  options.quiet = true;
  const auto result = train::train(config, data, options);
  REQUIRE(result.finished);

  // The Prod set of the held-out clip, scored as ais eval does.
  const auto set = schedules::make_eval_set(schedules::EvalSetKind::kProd, data.clips, data.test,
                                            &data.normalizer);
  std::vector<eval::EvalSequence> sequences;
  for (size_t e = 0; e < set.clips.size(); ++e) {
    const auto& c = data.clips[set.clips[e]];
    auto pose = rig::make_root_relative(c.pose, c.schema, c.root_controller);
    sequences.push_back({c.name, data.normalizer.normalise(pose), set.keys[e]});
  }
  // Bounded inputs: the prop's swing is a few tens of floored sigmas, not thousands.
  CHECK(sequences[0].pose.abs().max().item<float>() < 100);
  const auto subject = eval::make_subject(dir + "/best.ckpt");
  const auto ais = eval::evaluate_sequences(sequences, subject.predictor, data.schema);
  const auto slerp = eval::evaluate_sequences(sequences, eval::make_baseline("slerp"), data.schema);
  INFO("AIS-BiLSTM Prod STL1 " << ais.stl1 << ", SLERP " << slerp.stl1);
  REQUIRE(std::isfinite(ais.stl1));
  REQUIRE(std::isfinite(slerp.stl1));
  CHECK(slerp.stl1 > 0);
  CHECK(ais.stl1 <= 2 * slerp.stl1);
  // The checkpoint routes the prop through interpolation: it predicts what SLERP does there.
  const auto& seq = sequences[0];
  const int64_t n = seq.pose.size(0);
  const auto batch = rig::make_masked_batch(seq.pose.unsqueeze(0),
                                            rig::keymask_from_indices(seq.keys, n).unsqueeze(0),
                                            torch::tensor(std::vector<int64_t>{n}));
  const auto slots = torch::tensor(std::vector<int64_t>{prop, prop + 1, prop + 2});
  const auto ais_prop = subject.predictor(batch, data.schema).index_select(2, slots);
  const auto slerp_prop = eval::make_baseline("slerp")(batch, data.schema).index_select(2, slots);
  CHECK(torch::allclose(ais_prop, slerp_prop, 1e-5, 1e-5));
  fs::remove_all(dir);
}

TEST_CASE("train.val_at_start: the starting model is a candidate for the best checkpoint", "[train]") {
  std::vector<rig::Clip> clips;
  for (int i = 0; i < 6; ++i) clips.push_back(prop_clip("clip" + std::to_string(i), 60, i, false));
  auto data = train::prepare_data(std::move(clips), 0.0, "clip5", 0.2, 0, 32);
  REQUIRE(!data.val.empty());
  const auto dir = train_temp_dir("val_at_start");
  // A head that starts at the spline baseline, and a learning rate of 1 that wrecks it within
  // two steps: the start must stay the best checkpoint.
  const std::string text =
      "name: start\n"
      "data: {window: 32, eval_window: 32, eval_stride: 32}\n"
      "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 8}}\n"
      "  head: {name: ais, interpolation_prior: true, interpolation: spline, synthesis: residual,\n"
      "         mlp: {depth: 1}}\n"
      "schedule: {name: production}\n"
      "train: {steps: 4, batch_size: 4, val_every: 2, log_every: 2, threads: 1, workers: 1,\n"
      "        loss: l1, optim: {lr: 1.0, warmup_steps: 0, grad_clip: 0}";
  auto validations = [&](const std::string& run, const std::string& extra) {
    const auto config = train::read_run_config(config::Document::from_string(text + extra + "}\n"));
    train::TrainerOptions options;
    options.run_dir = dir + "/" + run;
    options.quiet = true;
    const auto result = train::train(config, data, options);
    REQUIRE(result.finished);
    std::vector<std::pair<int64_t, double>> records;
    std::ifstream in(dir + "/" + run + "/metrics.jsonl");
    for (std::string line; std::getline(in, line);) {
      const auto r = nlohmann::json::parse(line);
      if (r.contains("val_stl1")) records.emplace_back(r["step"].get<int64_t>(), r["val_stl1"].get<double>());
    }
    return std::make_pair(records, result.best_val_stl1);
  };
  const auto [with, best] = validations("with", ", val_at_start: true");
  REQUIRE(with.size() == 3);
  CHECK(with[0].first == 0);
  CHECK(with[1].first == 2);
  CHECK(with[2].first == 4);
  CHECK(with[1].second > with[0].second);  // training made it worse
  CHECK(best == with[0].second);
  CHECK(models::load_checkpoint(dir + "/with/best.ckpt").metadata["step"] == 0);
  // Off (the default): the first validation is after val_every steps.
  const auto without = validations("without", "").first;
  REQUIRE(without.size() == 2);
  CHECK(without[0].first == 2);
  fs::remove_all(dir);
}

TEST_CASE("train.val_metric keyframe_sets validates models of any training schedule on the same keys",
          "[train]") {
  std::vector<rig::Clip> clips;
  for (int i = 0; i < 6; ++i) clips.push_back(prop_clip("clip" + std::to_string(i), 60, i, false));
  auto data = train::prepare_data(std::move(clips), 0.0, "clip5", 0.2, 0, 32);
  REQUIRE(!data.val.empty());
  const auto dir = train_temp_dir("val_sets");
  // The step-0 validation of the same starting model (same seed), trained on two schedules.
  auto start_record = [&](const std::string& schedule, const std::string& metric) {
    const std::string text =
        "name: sets\n"
        "data: {window: 32, eval_window: 32, eval_stride: 32}\n"
        "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 8}}\n  head: {name: ais, mlp: {depth: 1}}\n"
        "schedule: {name: " + schedule + ", interval: 3}\n"
        "train: {steps: 2, batch_size: 4, val_every: 2, log_every: 2, threads: 1, workers: 1, val_at_start: true,\n"
        "        val_metric: " + metric + "}\n";
    const auto config = train::read_run_config(config::Document::from_string(text));
    train::TrainerOptions options;
    options.run_dir = dir + "/" + schedule + "_" + metric;
    options.quiet = true;
    REQUIRE(train::train(config, data, options).finished);
    std::ifstream in(options.run_dir + "/metrics.jsonl");
    for (std::string line; std::getline(in, line);) {
      const auto r = nlohmann::json::parse(line);
      if (r.contains("val_" + metric) && r["step"] == 0) return r;
    }
    FAIL("no step-0 validation in " << options.run_dir);
    return nlohmann::json();
  };
  // stl1 validates on each schedule's own keys: a keypose every 3 frames is easier than r = 0.9.
  const auto uniform_own = start_record("uniform", "stl1")["val_stl1"].get<double>();
  const auto random_own = start_record("random", "stl1")["val_stl1"].get<double>();
  CHECK(uniform_own != Approx(random_own).epsilon(1e-3));
  const auto uniform_sets = start_record("uniform", "keyframe_sets");
  const auto random_sets = start_record("random", "keyframe_sets");
  CHECK(uniform_sets["val_keyframe_sets"].get<double>() == random_sets["val_keyframe_sets"].get<double>());
  const double mean = (uniform_sets["val_algo"].get<double>() + uniform_sets["val_rand"].get<double>() +
                       uniform_sets["val_prod"].get<double>()) / 3;
  CHECK(uniform_sets["val_keyframe_sets"].get<double>() == Approx(mean).epsilon(1e-12));
  // The sets differ from each other (their keys do).
  CHECK(uniform_sets["val_algo"].get<double>() != uniform_sets["val_rand"].get<double>());
  fs::remove_all(dir);
}

TEST_CASE("a config with three mistakes reports all three with paths and suggestions", "[train]") {
  const auto dir = train_temp_dir("cfg");
  const auto path = write(dir + "/bad.yaml",
                          "train:\n  setps: 100\n  batch_size: -3\nmodel:\n  head: {name: aiss}\n");
  try {
    train::load_run_config(path);
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(e.issues().size() == 3);
    CHECK_THAT(msg, Catch::Contains("train.setps") && Catch::Contains("did you mean 'steps'"));
    CHECK_THAT(msg, Catch::Contains("train.batch_size") && Catch::Contains(">= 1"));
    CHECK_THAT(msg, Catch::Contains("model.head.name") && Catch::Contains("did you mean 'ais'") &&
                        Catch::Contains("known:"));
    CHECK(e.error_class() == core::ErrorClass::kConfig);
  }
  // The CLI exits non-zero (the config class) without starting work.
  CHECK(run_ais({"train", "--config", path, "--run-dir", dir + "/run", "--quiet"}) == 4);
  CHECK(!fs::exists(dir + "/run"));
  fs::remove_all(dir);
}

TEST_CASE("train.loss_reduction is frames or sequences, and reaches the resolved config", "[train]") {
  const auto dir = train_temp_dir("reduction");
  const auto path = write(dir + "/run.yaml", "train: {loss_reduction: sequences}\n");
  const auto c = train::load_run_config(path);
  CHECK(c.train.loss_reduction == "sequences");
  CHECK(train::load_run_config(write(dir + "/default.yaml", "train: {}\n")).train.loss_reduction == "frames");
  CHECK(train::to_json(c)["train"]["loss_reduction"] == "sequences");
  try {
    train::load_run_config(path, {"train.loss_reduction=sequence"});
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    CHECK(e.issues().size() == 1);
    CHECK_THAT(std::string(e.what()), Catch::Contains("train.loss_reduction") &&
                                          Catch::Contains("sequences"));
  }
  fs::remove_all(dir);
}

TEST_CASE("train.val_metric is stl1, keyframe_sets or lafan1_l2p, and logs name it", "[train]") {
  const auto dir = train_temp_dir("val_metric");
  const auto path = write(dir + "/run.yaml", "train: {val_metric: lafan1_l2p}\n");
  const auto c = train::load_run_config(path);
  CHECK(c.train.val_metric == "lafan1_l2p");
  CHECK(train::val_metric_label(c.train.val_metric) == "lafan1_l2p");
  CHECK(train::val_metric_label(train::load_run_config(write(dir + "/d.yaml", "train: {}\n")).train.val_metric) ==
        "STL1");
  CHECK_THROWS_WITH(train::load_run_config(path, {"train.val_metric=lafan1_l2q"}),
                    Catch::Contains("train.val_metric") && Catch::Contains("lafan1_l2p"));
  fs::remove_all(dir);
}

TEST_CASE("data.test_pattern and data.val_group must be regular expressions", "[train]") {
  const auto dir = train_temp_dir("pattern");
  const auto path = write(dir + "/run.yaml", "data: {test_pattern: '_Run$', val_group: '_([A-Za-z]+)$'}\n");
  const auto c = train::load_run_config(path);
  CHECK(c.data.test_pattern == "_Run$");
  CHECK(c.data.val_group == "_([A-Za-z]+)$");
  CHECK(train::to_json(c)["data"]["val_group"] == "_([A-Za-z]+)$");
  try {
    train::load_run_config(path, {"data.test_pattern=_Run(", "data.val_group=_([A-Z"});
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    CHECK(e.issues().size() == 2);
    CHECK_THAT(std::string(e.what()), Catch::Contains("data.test_pattern: '_Run('") &&
                                          Catch::Contains("data.val_group: '_([A-Z'") &&
                                          Catch::Contains("is not a regular expression"));
  }
  fs::remove_all(dir);
}

TEST_CASE("data.val_group: validation holds out whole groups, never half of one", "[train]") {
  CHECK(train::clip_group("Female_RunningJump", "_([A-Za-z]+)$") == "RunningJump");
  CHECK(train::clip_group("Man_Run", "_[A-Za-z]+$") == "_Run");  // no capture group: the match
  CHECK(train::clip_group("Man_Run", "^Robot") == "Man_Run");    // no match: the clip alone
  CHECK(train::clip_group("Man_Run", "") == "Man_Run");
  CHECK_THROWS_WITH(train::clip_group("Man_Run", "_(["), Catch::Contains("val_group '_([' is not a regular expression"));
  const std::vector<std::string> actions = {"Clapping", "Death", "Idle", "Jump", "Punch", "Roll",
                                            "Run", "RunningJump", "Sitting", "Standing"};
  std::vector<rig::Clip> clips;
  for (const auto& a : actions) {
    for (const auto* who : {"Female_", "Man_"}) {
      clips.push_back(prop_clip(who + a, 40, static_cast<uint64_t>(clips.size()), false));
    }
  }
  const auto action_of = [&](const train::PreparedData& d, int i) {
    return train::clip_group(d.clips[static_cast<size_t>(i)].name, "_([A-Za-z]+)$");
  };
  for (uint64_t seed = 0; seed < 4; ++seed) {
    const auto d = train::prepare_data(clips, 0.0, "_Run$", 0.25, seed, 16, "_([A-Za-z]+)$");
    INFO("split seed " << seed);
    REQUIRE(d.test.size() == 2);
    CHECK(d.train.size() + d.val.size() + d.test.size() == clips.size());
    CHECK(d.val.size() == 4);  // 2 of the 9 training actions (25 %, rounded), both characters
    std::set<std::string> train_actions, val_actions;
    for (int i : d.train) train_actions.insert(action_of(d, i));
    for (int i : d.val) val_actions.insert(action_of(d, i));
    CHECK(val_actions.size() == 2);
    for (const auto& a : val_actions) CHECK(train_actions.count(a) == 0);
    CHECK(train_actions.count("Run") == 0);
    CHECK(val_actions.count("Run") == 0);
  }
  // Without groups the same split validates on single clips, and some action then has one
  // character in training and the other in validation: the leak val_group closes.
  bool leaked = false;
  for (uint64_t seed = 0; seed < 4 && !leaked; ++seed) {
    const auto d = train::prepare_data(clips, 0.0, "_Run$", 0.25, seed, 16);
    std::set<std::string> train_actions;
    for (int i : d.train) train_actions.insert(action_of(d, i));
    for (int i : d.val) leaked = leaked || train_actions.count(action_of(d, i)) > 0;
  }
  CHECK(leaked);
}

TEST_CASE("a truncating schedule with augmentation is a config error when the config is read",
          "[train]") {
  const auto dir = train_temp_dir("truncating");
  const auto path = write(dir + "/run.yaml", "schedule: {name: transition, augmentation: 2}\n");
  try {
    train::load_run_config(path);
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("schedule.augmentation") &&
                                          Catch::Contains("takes no augmentation"));
  }
  CHECK(train::load_run_config(path, {"schedule.augmentation=0"}).schedule.name == "transition");
  fs::remove_all(dir);
}

TEST_CASE(
    "data.on_bad_file: error stops at a malformed clip file, skip leaves it out and counts it",
    "[train][curves]") {
  const auto dir = train_temp_dir("bad_file");
  fs::create_directories(dir + "/clips");
  io::write_curves(testing::object_action("Act_A", 40, 0.2, true), dir + "/clips/a.keys.json");
  io::write_curves(testing::object_action("Act_C", 36, 0.9, false), dir + "/clips/c.keys.json");
  const std::string text = io::format_curves(testing::object_action("Act_B", 40, 0.5, true));
  const std::string bad = dir + "/clips/b.keys.json";
  write(bad, text.substr(0, text.size() / 2));  // cut short, as by a full disk
  const auto cfg = write(
      dir + "/run.yaml",
      "name: bad_file\n"
      "data:\n  source: files\n  paths: [" +
          dir +
          "/clips]\n"
          "  window: 16\n  eval_window: 16\n  eval_stride: 16\n  test_fraction: 0.0\n"
          "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 8}}\n"
          "  head: {name: ais, mlp: {depth: 2, width: 8}}\n"
          "schedule: {name: random, ratio: 0.8}\n"
          "train: {steps: 2, batch_size: 2, val_every: 2, log_every: 1, threads: 1, workers: 1}\n");

  // The key is validated like every other.
  try {
    train::load_run_config(cfg, {"data.on_bad_file=skp"});
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("data.on_bad_file") &&
                                          Catch::Contains("did you mean 'skip'") &&
                                          Catch::Contains("error, skip"));
  }
  // Default, error: the file's own parse error, and no run is started.
  const auto strict = train::load_run_config(cfg);
  CHECK(strict.data.on_bad_file == "error");
  try {
    train::load_training_data(strict);
    FAIL("no error");
  } catch (const core::ParseError& e) {
    CHECK(e.file() == bad);
    CHECK(e.line() > 1);
  }
  CHECK(run_ais({"--log-level", "off", "train", "--config", cfg, "--run-dir", dir + "/strict",
                 "--quiet"}) == 3);
  CHECK(!fs::exists(dir + "/strict/meta.json"));

  // skip: the two good clips train; the bad one is logged and listed in meta.json.
  const auto lenient = train::load_run_config(cfg, {"data.on_bad_file=skip"});
  CHECK(train::to_json(lenient)["data"]["on_bad_file"] == "skip");
  const auto prepared = train::load_training_data(lenient);
  CHECK(prepared.clips.size() == 2);
  REQUIRE(prepared.skipped_files.size() == 1);
  CHECK_THAT(prepared.skipped_files[0],
             Catch::StartsWith(bad + ":") && Catch::Contains("invalid JSON"));
  std::string output;
  REQUIRE(
      testing::run_ais_captured({"--log-level", "warn", "train", "--config", cfg,
                                 "data.on_bad_file=skip", "--run-dir", dir + "/lenient", "--quiet"},
                                output) == 0);
  CHECK_THAT(output, Catch::Contains("skipping " + prepared.skipped_files[0]));
  const auto meta = nlohmann::json::parse(file_bytes(dir + "/lenient/meta.json"));
  CHECK(meta["skipped_files"] == 1);
  CHECK(meta["skipped"] == nlohmann::json::array({prepared.skipped_files[0]}));
  fs::remove_all(dir);
}

TEST_CASE("defaults includes and overrides resolve in order", "[train]") {
  const auto dir = train_temp_dir("defaults");
  write(dir + "/base.yaml", "train: {steps: 10, batch_size: 3}\nmodel: {head: {name: direct}}\n");
  const auto path = write(dir + "/run.yaml", "defaults: base.yaml\ntrain: {steps: 20}\n");
  auto c = train::load_run_config(path, {"train.optim.lr=0.5"});
  CHECK(c.train.steps == 20);      // the file overrides its defaults
  CHECK(c.train.batch_size == 3);  // untouched defaults stay
  CHECK(c.model.head.name == "direct");
  CHECK(c.train.optim.lr == 0.5);  // command-line override
  // The resolved config reads back to the same values.
  auto again = train::read_run_config(config::Document::from_string(train::to_json(c).dump()));
  CHECK(train::to_json(again) == train::to_json(c));
  fs::remove_all(dir);
}

TEST_CASE("learning rate: linear warm-up then cosine or step decay", "[train]") {
  train::OptimConfig o;
  o.lr = 1.0;
  o.warmup_steps = 10;
  o.min_lr_ratio = 0.0;
  CHECK(train::learning_rate(o, 0, 110) == Approx(0.1));
  CHECK(train::learning_rate(o, 9, 110) == Approx(1.0));
  CHECK(train::learning_rate(o, 10, 110) == Approx(1.0));
  CHECK(train::learning_rate(o, 60, 110) == Approx(0.5));
  CHECK(train::learning_rate(o, 110, 110) == Approx(0.0).margin(1e-12));
  o.lr_schedule = "step";
  o.step_every = 20;
  o.step_gamma = 0.5;
  CHECK(train::learning_rate(o, 45, 110) == Approx(0.25));
}

TEST_CASE("training batches depend only on (seed, step), whatever the threads", "[train]") {
  auto clips = data::load_clips({testing::data_dir() + "/quaternius/Male_Casual"});
  auto data = train::prepare_data(std::move(clips), 0.1, "", 0.1, 0, 16);
  schedules::ScheduleOptions so;
  so.name = "dba";
  so.augmentation = 2;
  auto schedule = schedules::make_schedule(so);
  auto a = train::make_training_batch(data, *schedule, 5, 42, 4, 16);
  auto b = train::make_training_batch(data, *schedule, 5, 42, 4, 16);
  auto c = train::make_training_batch(data, *schedule, 6, 42, 4, 16);
  CHECK(a.target.equal(b.target));
  CHECK(a.masked.keymask.equal(b.masked.keymask));
  CHECK(!(a.target.equal(c.target) && a.masked.keymask.equal(c.masked.keymask)));
  train::PipelineOptions po;
  po.batch_size = 4;
  po.window = 16;
  po.seed = 42;
  po.workers = 3;
  po.prefetch = 2;
  po.first_step = 3;
  po.last_step = 9;
  train::BatchPipeline pipeline(data, schedule, po);
  for (int64_t step = 3; step < 9; ++step) {
    auto batch = pipeline.next();
    auto direct = train::make_training_batch(data, *schedule, step, 42, 4, 16);
    CHECK(batch.step == step);
    CHECK(batch.target.equal(direct.target));
    CHECK(batch.masked.s0.equal(direct.masked.s0));
  }
  // The normaliser maps training translations to roughly unit-3σ scale.
  CHECK(data.normalizer.scale().size(0) == data.schema.pose_dim());
  // No worker: an error, not a next() that waits for ever.
  po.workers = 0;
  CHECK_THROWS_WITH(train::BatchPipeline(data, schedule, po),
                    Catch::Contains("workers must be >= 1, got 0"));
}

TEST_CASE("SIGKILL mid-run then --resume gives the weights of an uninterrupted run", "[train]") {
  const auto dir = train_temp_dir("kill");
  const auto cfg = tiny_config(dir, 200);
  REQUIRE(run_ais({"train", "--config", cfg, "--run-dir", dir + "/straight", "--quiet"}) == 0);

  pid_t pid = 0;
  run_ais({"train", "--config", cfg, "--run-dir", dir + "/killed", "--quiet"}, &pid);
  // Wait for a checkpoint past the first one, then kill without warning.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  bool killed_mid_run = false;
  while (std::chrono::steady_clock::now() < deadline) {
    std::error_code ec;
    const auto target = fs::read_symlink(dir + "/killed/last", ec).string();
    if (!ec && target >= "checkpoints/step_00000060") {
      killed_mid_run = !fs::exists(dir + "/killed/done");
      ::kill(pid, SIGKILL);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  REQUIRE(killed_mid_run);
  REQUIRE(WIFSIGNALED(status));
  // Without --resume an existing run is refused; with it, training continues.
  CHECK(run_ais({"train", "--config", cfg, "--run-dir", dir + "/killed", "--quiet"}) == 2);
  REQUIRE(run_ais({"train", "--config", cfg, "--run-dir", dir + "/killed", "--resume",
                   "--quiet"}) == 0);
  CHECK(fs::read_symlink(dir + "/killed/last") == fs::read_symlink(dir + "/straight/last"));
  const auto final_rel = fs::read_symlink(dir + "/straight/last").string();
  CHECK(file_bytes(dir + "/killed/" + final_rel + "/model.ckpt") ==
        file_bytes(dir + "/straight/" + final_rel + "/model.ckpt"));
  CHECK(file_bytes(dir + "/killed/best.ckpt") == file_bytes(dir + "/straight/best.ckpt"));
  // The run directory holds the resolved config, the git revision and the seed.
  CHECK(fs::exists(dir + "/straight/config.yaml"));
  const auto meta = file_bytes(dir + "/straight/meta.json");
  CHECK_THAT(meta, Catch::Contains("git_revision") && Catch::Contains("\"seed\": 0"));
  fs::remove_all(dir);
}

namespace {

// Parameters of a few shapes in two groups (the second with its own lr and, for Adam, no decay),
// the same values in both copies.
std::vector<torch::Tensor> optimizer_params(uint64_t seed) {
  torch::manual_seed(static_cast<int64_t>(seed));
  std::vector<torch::Tensor> out;
  for (auto shape : std::vector<std::vector<int64_t>>{{70000}, {33, 17}, {5}}) {
    out.push_back(torch::randn(shape).requires_grad_(true));
  }
  return out;
}

template <typename Optimizer, typename Options>
std::unique_ptr<torch::optim::Optimizer> two_groups(const std::vector<torch::Tensor>& p,
                                                    Options base) {
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(std::vector<torch::Tensor>{p[0], p[1]}, std::make_unique<Options>(base));
  groups.emplace_back(std::vector<torch::Tensor>{p[2]},
                      std::make_unique<Options>(Options(base).lr(0.03).weight_decay(0)));
  return std::make_unique<Optimizer>(std::move(groups), base);
}

// Runs `steps` steps with the same random gradients (the last parameter gets none on odd
// steps); returns the largest difference between the two parameter sets.
double max_param_difference(torch::optim::Optimizer& a, const std::vector<torch::Tensor>& pa,
                            torch::optim::Optimizer& b, const std::vector<torch::Tensor>& pb,
                            int steps) {
  for (int s = 0; s < steps; ++s) {
    for (size_t i = 0; i < pa.size(); ++i) {
      pa[i].mutable_grad().reset();
      pb[i].mutable_grad().reset();
      if (i + 1 == pa.size() && s % 2 == 1) continue;
      auto g = torch::randn(pa[i].sizes()) * (s + 1);
      pa[i].mutable_grad() = g.clone();
      pb[i].mutable_grad() = g.clone();
    }
    a.step();
    b.step();
  }
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) {
    worst = std::max(worst, (pa[i] - pb[i]).abs().max().item<double>());
  }
  return worst;
}

}  // namespace

TEST_CASE("fused Adam and AdamW equal torch's optimizers, state files included", "[train]") {
  const ThreadsRestored restore_threads;
  for (int threads : {1, 2}) {
    at::set_num_threads(threads);
    auto pa = optimizer_params(3), pb = optimizer_params(3);
    auto base = torch::optim::AdamOptions(2e-3).betas({0.8, 0.95}).weight_decay(0.1);
    auto fused = two_groups<train::FusedAdam>(pa, base);
    auto reference = two_groups<torch::optim::Adam>(pb, base);
    CHECK(max_param_difference(*fused, pa, *reference, pb, 7) < 1e-6);

    // Saved by the fused one, loaded into torch's and the other way: both continue as one.
    torch::serialize::OutputArchive out_f, out_r;
    fused->save(out_f);
    reference->save(out_r);
    std::ostringstream bytes_f, bytes_r;
    out_f.save_to(bytes_f);
    out_r.save_to(bytes_r);
    auto pa2 = optimizer_params(3), pb2 = optimizer_params(3);
    for (size_t i = 0; i < pa.size(); ++i) {
      torch::NoGradGuard no_grad;
      pa2[i].copy_(pb[i]);
      pb2[i].copy_(pa[i]);
    }
    auto fused2 = two_groups<train::FusedAdam>(pa2, base);
    auto reference2 = two_groups<torch::optim::Adam>(pb2, base);
    torch::serialize::InputArchive in_r, in_f;
    std::istringstream read_r(bytes_r.str()), read_f(bytes_f.str());
    in_r.load_from(read_r);
    in_f.load_from(read_f);
    fused2->load(in_r);
    reference2->load(in_f);
    CHECK(max_param_difference(*fused2, pa2, *reference2, pb2, 3) < 1e-6);

    auto qa = optimizer_params(4), qb = optimizer_params(4);
    auto wbase = torch::optim::AdamWOptions(1e-2).weight_decay(0.05);
    auto fused_w = two_groups<train::FusedAdamW>(qa, wbase);
    auto reference_w = two_groups<torch::optim::AdamW>(qb, wbase);
    CHECK(max_param_difference(*fused_w, qa, *reference_w, qb, 7) < 1e-6);
  }
}

TEST_CASE("clear_gradients drops the gradients, and a parameter without one is not stepped",
          "[train]") {
  auto p = optimizer_params(5);
  auto adam = two_groups<train::FusedAdam>(p, torch::optim::AdamOptions(0.1));
  for (auto& t : p) t.sum().backward();
  train::clear_gradients(*adam);
  for (auto& t : p) CHECK_FALSE(t.grad().defined());
  const auto before = p[2].clone();
  p[0].sum().backward();
  adam->step();
  CHECK(torch::equal(p[2], before));
  CHECK_FALSE(torch::equal(p[0], optimizer_params(5)[0]));
}

TEST_CASE("train.precision: the run records the precision it trained in; bf16 without native "
          "support trains in fp32",
          "[train][precision]") {
  std::vector<rig::Clip> clips;
  for (int i = 0; i < 4; ++i) clips.push_back(prop_clip("clip" + std::to_string(i), 60, i, false));
  auto data = train::prepare_data(std::move(clips), 0.0, "clip3", 0.0, 0, 32);
  const auto dir = train_temp_dir("precision");
  const std::string text =
      "name: precision\n"
      "data: {window: 32, eval_window: 32, eval_stride: 32}\n"
      "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 8}}\n"
      "  head: {name: ais, mlp: {depth: 1}}\n"
      "schedule: {name: production}\n"
      "train: {steps: 2, batch_size: 4, val_every: 2, log_every: 2, threads: 1, workers: 1,\n"
      "        precision: bf16}\n";
  auto trained_in = [&](const std::string& run) {
    train::TrainerOptions options;
    options.run_dir = dir + "/" + run;
    options.quiet = true;
    const auto result =
        train::train(train::read_run_config(config::Document::from_string(text)), data, options);
    REQUIRE(result.finished);
    const auto meta = nlohmann::json::parse(core::read_text_file(dir + "/" + run + "/meta.json"));
    const auto config =
        nlohmann::json::parse(core::read_text_file(dir + "/" + run + "/config.json"));
    CHECK(config["train"]["precision"] == "bf16");  // the request, as configured
    return meta["precision"].get<std::string>();
  };
  {
    struct Disabled {  // unset again even when a REQUIRE fails
      Disabled() { ::setenv("AISLIB_DISABLE_BF16", "1", 1); }
      ~Disabled() { ::unsetenv("AISLIB_DISABLE_BF16"); }
      Disabled(const Disabled&) = delete;
      Disabled& operator=(const Disabled&) = delete;
    } disabled;
    CHECK(trained_in("forced_fp32") == "fp32");
  }
  CHECK(trained_in("native") == (models::bf16_supported() ? "bf16" : "fp32"));
}

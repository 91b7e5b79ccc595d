// Reliability and safety (issue 11): fuzz regressions, crash-safe files, the run lock, NaN
// reports, untrusted checkpoints and configs, bad numeric input and the CLI's exit codes.
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../fuzz/targets.h"
#include "aislib/config/paths.h"
#include "aislib/config/reader.h"
#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/lock.h"
#include "aislib/core/logging.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/masking.h"
#include "aislib/train/config.h"
#include "aislib/train/experiment.h"
#include "aislib/train/pipeline.h"
#include "aislib/train/trainer.h"
#include "support.h"

namespace fs = std::filesystem;
using namespace aislib;

namespace {

std::string rel_temp_dir(const std::string& name) { return testing::temp_dir("aislib_rel", name); }

// The tool with its logging off: these tests assert on exit codes and files.
int run_ais_quiet(std::vector<std::string> args) {
  args.insert(args.begin(), {"--log-level", "off"});
  return testing::run_ais(args);
}

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

/// The message of the core::Error that `f` throws; fails the test if it throws nothing or
/// anything else.
template <typename F>
std::string error_of(F&& f, core::ErrorClass expected) {
  try {
    f();
  } catch (const core::Error& e) {
    CHECK(static_cast<int>(e.error_class()) == static_cast<int>(expected));
    return e.what();
  }
  FAIL("expected a core::Error");
  return "";
}

config::ModelConfig tiny_rig_model_config() {
  auto doc = config::Document::from_string(
      "model: {rig: {rotations: 1, translations: 1}, encoder: {name: bilstm, bilstm: {layers: 1, "
      "hidden: 4}}, head: {name: ais, mlp: {depth: 2, width: 4}}}");
  config::Diagnostics diag;
  auto c = models::read_model_config(doc.root(diag).section("model"));
  diag.throw_if_any("tiny");
  return c;
}

/// A saved tiny checkpoint (D = 9) and its config.
std::string save_tiny_checkpoint(const std::string& path, uint64_t seed = 1) {
  const auto config = tiny_rig_model_config();
  const auto schema = models::schema_from_config(config.rig);
  torch::manual_seed(seed);
  auto model = models::build_model(config, schema);
  models::save_checkpoint(path, *model, config, schema, nullptr, {{"step", 7}});
  return path;
}

/// Rewrites a checkpoint's JSON header (re-laying the data and fixing size and checksum), as a
/// hostile or buggy writer could.
std::string with_header(const std::string& bytes,
                        const std::function<void(nlohmann::json&)>& edit) {
  uint64_t h = 0;
  std::memcpy(&h, bytes.data() + 16, 8);
  auto header = nlohmann::json::parse(bytes.substr(32, h));
  auto align = [](size_t n) { return (n + 63) / 64 * 64; };
  const std::string data = bytes.substr(align(32 + h), bytes.size() - 8 - align(32 + h));
  edit(header);
  const std::string text = header.dump();
  std::string out(align(32 + text.size()) + data.size() + 8, '\0');
  std::memcpy(&out[0], bytes.data(), 16);
  const uint64_t hs = text.size(), total = out.size();
  std::memcpy(&out[16], &hs, 8);
  std::memcpy(&out[24], &total, 8);
  std::memcpy(&out[32], text.data(), text.size());
  std::memcpy(&out[align(32 + text.size())], data.data(), data.size());
  const uint64_t sum = models::fnv1a64(out.data(), out.size() - 8);
  std::memcpy(&out[out.size() - 8], &sum, 8);
  return out;
}

/// Four clips of 40 frames on a D = 9 rig (one 6D rotation, one translation).
std::vector<rig::Clip> tiny_clips() {
  const auto schema = models::schema_from_config(tiny_rig_model_config().rig);
  std::vector<rig::Clip> clips;
  torch::manual_seed(5);
  for (int i = 0; i < 4; ++i) {
    rig::Clip c;
    c.name = "clip" + std::to_string(i);
    c.source = c.name + ".bvh";
    c.schema = schema;
    c.pose = torch::rand({40, schema.pose_dim()});
    c.discrete = torch::zeros({40, 0}, torch::kLong);
    clips.push_back(std::move(c));
  }
  return clips;
}

train::RunConfig tiny_run_config(int64_t steps) {
  return train::read_run_config(config::Document::from_string(
      "name: tiny\n"
      "data: {window: 16, eval_window: 16, eval_stride: 16}\n"
      "model: {encoder: {name: bilstm, bilstm: {layers: 1, hidden: 4}},"
      " head: {name: ais, mlp: {depth: 2, width: 4}}}\n"
      "train: {steps: " +
      std::to_string(steps) +
      ", batch_size: 2, val_every: 2, log_every: 1, threads: 1, workers: 1,"
      " optim: {warmup_steps: 1}}\n"));
}

/// RLIMIT_FSIZE for a scope, with SIGXFSZ ignored so that a write past it fails with EFBIG:
/// a full disk without a tmpfs. Restored (and the signal) on exit.
class FileSizeLimit {
 public:
  FileSizeLimit() {
    ::getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = ::signal(SIGXFSZ, SIG_IGN);
  }
  void set(rlim_t bytes) {
    rlimit lim = old_;
    lim.rlim_cur = bytes;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &lim) == 0);
  }
  void lift() { ::setrlimit(RLIMIT_FSIZE, &old_); }
  ~FileSizeLimit() {
    lift();
    ::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  sighandler_t old_handler_{};
};

const char* kBvh =
    "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition "
    "Zrotation Yrotation Xrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\n"
    "Frames: 2\nFrame Time: 0.0333333\n0 1 2 3 4 5\n6 7 8 9 10 11\n";

std::string edit(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

}  // namespace

TEST_CASE("every fuzz regression input ends in a clean core::Error or parses", "[reliability]") {
  const fs::path root = fs::path(testing::source_dir()) / "tests" / "fuzz_regressions";
  REQUIRE(fs::is_directory(root));
  core::set_log_level(core::LogLevel::kOff);
  int inputs = 0;
  for (const auto& [target, run] : fuzz::targets()) {
    if (!fs::is_directory(root / target)) continue;
    for (const auto& entry : fs::directory_iterator(root / target)) {
      if (entry.path().filename().string().rfind("README", 0) == 0) continue;
      INFO("fuzz regression " << entry.path().string());
      const std::string bytes = bytes_of(entry.path().string());
      // A core::Error (bad input, said clearly) or success; a crash or another exception fails.
      CHECK_NOTHROW(fuzz::run_one(target, bytes));
      ++inputs;
    }
  }
  core::set_log_level(core::LogLevel::kWarn);
  CHECK(inputs > 0);
}

TEST_CASE("checkpoints whose tensors disagree with their own config are rejected",
          "[reliability]") {
  const auto dir = rel_temp_dir("ckpt");
  const auto path = save_tiny_checkpoint(dir + "/m.ckpt");
  const std::string good = bytes_of(path);
  CHECK_NOTHROW(models::load_checkpoint_bytes(good, "m.ckpt"));

  SECTION("a renamed tensor") {
    write_bytes(path, with_header(good, [](nlohmann::json& h) {
                  h["tensors"][0]["name"] = "encoder.evil";
                }));
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      "checkpoint " + path +
                          " has no parameter 'encoder.forward_lstm.0.weight_ih_l0' (model shape "
                          "[16, 10])");
  }
  SECTION("a config that says another size than the tensors") {
    write_bytes(path, with_header(good, [](nlohmann::json& h) {
                  h["model"]["encoder"]["bilstm"]["hidden"] = 5;
                }));
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      "checkpoint " + path +
                          ": parameter 'encoder.forward_lstm.0.weight_ih_l0' has shape [16, 10] "
                          "in the checkpoint but [20, 10] in the model");
  }
  SECTION("a config describing a huge model is refused before it is allocated") {
    write_bytes(path, with_header(good, [](nlohmann::json& h) {
                  h["model"]["encoder"]["bilstm"]["hidden"] = 1000000000;
                }));
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      Catch::StartsWith("checkpoint " + path +
                                        ": its model config describes a model larger than the "));
  }
  SECTION("a shape whose element count overflows") {
    write_bytes(path, with_header(good, [](nlohmann::json& h) {
                  h["tensors"][0]["shape"] = {4294967296LL, 4294967296LL, 16};
                }));
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      Catch::Contains("tensor 'encoder.forward_lstm.0.weight_ih_l0' has a shape "
                                      "[4294967296,4294967296,16] larger than the file"));
  }
  SECTION("a stored config that does not validate is a checkpoint error, not a config error") {
    write_bytes(path, with_header(good, [](nlohmann::json& h) {
                  h["model"]["head"]["name"] = "exec('rm -rf /')";
                }));
    const auto message =
        error_of([&] { models::load_checkpoint(path); }, core::ErrorClass::kCheckpoint);
    CHECK_THAT(message, Catch::StartsWith("checkpoint " + path + ": invalid config " + path +
                                          " (model config)"));
    CHECK_THAT(message, Catch::Contains("unknown head 'exec('rm -rf /')'"));
  }
  SECTION("the pose dimension of the data must match the checkpoint's") {
    const auto ck = models::load_checkpoint(dir + "/m.ckpt");
    CHECK_NOTHROW(models::require_pose_dim(ck, path, 9));
    CHECK(error_of([&] { models::require_pose_dim(ck, path, 12, "clip 'x'"); },
                   core::ErrorClass::kData) ==
          "dimension mismatch: clip 'x' has D = 12 but checkpoint " + path +
              " was trained on D = 9");
  }
  fs::remove_all(dir);
}

TEST_CASE("a full disk while saving leaves the previous checkpoint intact", "[reliability]") {
  const auto dir = rel_temp_dir("full");
  const auto path = save_tiny_checkpoint(dir + "/m.ckpt", 1);
  const std::string before = bytes_of(path);
  const auto config = tiny_rig_model_config();
  const auto schema = models::schema_from_config(config.rig);
  torch::manual_seed(2);
  auto other = models::build_model(config, schema);
  {
    FileSizeLimit limit;
    limit.set(before.size() / 2);
    const auto message = error_of([&] { models::save_checkpoint(path, *other, config, schema); },
                                  core::ErrorClass::kIo);
    CHECK(message == "cannot write '" + path + "': File too large (the previous file is intact)");
  }
  CHECK(bytes_of(path) == before);
  CHECK_NOTHROW(models::load_checkpoint(path));
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().filename() == "m.ckpt");
  fs::remove_all(dir);
}

TEST_CASE("the trainer keeps the last good checkpoint on a full disk", "[reliability]") {
  const auto dir = rel_temp_dir("trainfull");
  const auto data = train::prepare_data(tiny_clips(), 0.0, "", 0.0, 0, 16);
  train::TrainerOptions to;
  to.run_dir = dir + "/run";
  to.quiet = true;
  FileSizeLimit limit;
  int validations = 0;
  std::string last_bytes;
  to.on_log = [&](const nlohmann::json& rec) {
    if (!rec.contains("val_stl1")) return;
    if (++validations == 2) {  // step 4: step 2's checkpoint is complete; the disk fills now
      last_bytes = bytes_of(to.run_dir + "/checkpoints/step_00000002/model.ckpt");
      limit.set(1024);
    }
  };
  const auto message =
      error_of([&] { train::train(tiny_run_config(6), data, to); }, core::ErrorClass::kIo);
  limit.lift();
  CHECK_THAT(message, Catch::Contains("File too large (the previous file is intact)"));
  CHECK(fs::read_symlink(to.run_dir + "/last") == "checkpoints/step_00000002");
  CHECK(bytes_of(to.run_dir + "/checkpoints/step_00000002/model.ckpt") == last_bytes);
  CHECK_NOTHROW(models::load_checkpoint(to.run_dir + "/last/model.ckpt"));
  CHECK(!fs::exists(to.run_dir + "/checkpoints/step_00000004"));  // the half-written step is gone
  CHECK(!fs::exists(to.run_dir + "/lock"));                       // released on the way out
  fs::remove_all(dir);
}

TEST_CASE("a corrupt training state is refused on resume, naming the file", "[reliability]") {
  const auto dir = rel_temp_dir("state");
  const auto data = train::prepare_data(tiny_clips(), 0.0, "", 0.0, 0, 16);
  train::TrainerOptions to;
  to.run_dir = dir + "/run";
  to.quiet = true;
  to.stop_after = 2;
  train::train(tiny_run_config(6), data, to);
  const std::string state = to.run_dir + "/checkpoints/step_00000002/state.pt";
  std::string bytes = bytes_of(state);
  bytes[bytes.size() / 2] ^= 1;
  write_bytes(state, bytes);
  to.resume = true;
  CHECK(error_of([&] { train::train(tiny_run_config(6), data, to); },
                 core::ErrorClass::kCheckpoint) ==
        "training state " + to.run_dir +
            "/checkpoints/step_00000002/state.pt: checksum "
            "mismatch: the file is corrupt");
  CHECK(bytes_of(state) == bytes);  // left as it was, for inspection
  fs::remove_all(dir);
}

TEST_CASE("a NaN loss stops the run with the step, the clips and the last good checkpoint",
          "[reliability]") {
  const auto dir = rel_temp_dir("nan");
  auto data = train::prepare_data(tiny_clips(), 0.0, "", 0.0, 0, 16);
  train::TrainerOptions to;
  to.run_dir = dir + "/run";
  to.quiet = true;
  to.stop_after = 3;
  train::train(tiny_run_config(8), data, to);
  const std::string last = to.run_dir + "/checkpoints/step_00000003";
  const std::string ckpt = bytes_of(last + "/model.ckpt");
  const std::string best = bytes_of(to.run_dir + "/best.ckpt");
  for (auto& c : data.clips) c.pose.fill_(std::nan(""));  // whatever window the step draws
  to.resume = true;
  to.stop_after = 0;
  const auto message =
      error_of([&] { train::train(tiny_run_config(8), data, to); }, core::ErrorClass::kData);
  CHECK_THAT(message,
             Catch::Matches("non-finite loss \\(nan\\) at step 3 on clips \\[clip[0-3]@[0-9]+, "
                            "clip[0-3]@[0-9]+\\]; last good checkpoint: " +
                            last));
  CHECK(bytes_of(last + "/model.ckpt") == ckpt);
  CHECK(bytes_of(to.run_dir + "/best.ckpt") == best);
  CHECK(fs::read_symlink(to.run_dir + "/last") == "checkpoints/step_00000003");
  fs::remove_all(dir);
}

TEST_CASE("a second process on a run directory refuses; a stale lock is taken over",
          "[reliability]") {
  const auto dir = rel_temp_dir("lock");
  int to_child[2], to_parent[2];
  REQUIRE(::pipe(to_child) == 0);
  REQUIRE(::pipe(to_parent) == 0);
  const pid_t holder = ::fork();
  REQUIRE(holder >= 0);
  if (holder == 0) {  // holds the lock until told to go; touches nothing but the lock
    {
      core::RunLock lock(dir);
      char c = 'L';
      (void)!::write(to_parent[1], &c, 1);
      (void)!::read(to_child[0], &c, 1);
    }
    ::_exit(0);
  }
  char c = 0;
  REQUIRE(::read(to_parent[0], &c, 1) == 1);
  const auto message = error_of([&] { core::RunLock second(dir); }, core::ErrorClass::kUsage);
  CHECK_THAT(message, Catch::StartsWith("run directory '" + dir + "' is in use by process " +
                                        std::to_string(holder) + " on host "));
  CHECK_THAT(message, Catch::Contains("(lock file " + dir + "/lock)"));
  // The trainer takes the same lock.
  const auto data = train::prepare_data(tiny_clips(), 0.0, "", 0.0, 0, 16);
  train::TrainerOptions to;
  to.run_dir = dir;
  to.quiet = true;
  CHECK_THAT(
      error_of([&] { train::train(tiny_run_config(2), data, to); }, core::ErrorClass::kUsage),
      Catch::Contains("is in use by process " + std::to_string(holder)));
  CHECK(!fs::exists(dir + "/last"));  // refused before any work
  (void)!::write(to_child[1], &c, 1);
  int status = 0;
  ::waitpid(holder, &status, 0);
  CHECK(!fs::exists(dir + "/lock"));  // a clean exit removes it

  // A process that dies holding the lock leaves the file, naming a pid that no longer runs.
  const pid_t crashed = ::fork();
  REQUIRE(crashed >= 0);
  if (crashed == 0) {
    new core::RunLock(dir);  // never destroyed: the process "crashes" with the lock held
    ::_exit(0);
  }
  ::waitpid(crashed, &status, 0);
  REQUIRE(fs::exists(dir + "/lock"));
  CHECK_THAT(bytes_of(dir + "/lock"), Catch::StartsWith(std::to_string(crashed) + " "));
  {
    core::RunLock taken(dir);
    CHECK(taken.stale_pid() == crashed);
    CHECK_THAT(bytes_of(dir + "/lock"), Catch::StartsWith(std::to_string(::getpid()) + " "));
  }
  for (int fd : {to_child[0], to_child[1], to_parent[0], to_parent[1]}) ::close(fd);
  fs::remove_all(dir);
}

TEST_CASE("output paths named by a config stay under the run directory", "[reliability]") {
  for (const std::string bad : {"../escape", "/etc/cron.d/x", "a/../b", "a//b", "..", ""}) {
    INFO("name '" << bad << "'");
    const auto doc = config::Document::from_string("name: '" + bad + "'\n", "c.yaml");
    const auto message = error_of([&] { train::read_run_config(doc); }, core::ErrorClass::kConfig);
    CHECK_THAT(message, Catch::Contains("c.yaml:1: name: "));
  }
  CHECK_THAT(config::path_component_problem("../x"),
             Catch::Contains("output paths from a config stay under the run directory"));
  CHECK(config::path_component_problem("table_a-heads.v2").empty());
  // A run name may nest plain names (the experiment runner names runs "experiment/variant/seed0").
  CHECK(train::read_run_config(config::Document::from_string("name: table/ais/seed0\n", "c.yaml"))
            .name == "table/ais/seed0");
  CHECK_THAT(config::path_component_problem("a/b"), Catch::Contains("is not a plain name"));

  const auto dir = rel_temp_dir("paths");
  std::ofstream(dir + "/e.yaml") << "experiment:\n  name: ../../outside\n"
                                    "  variants: {'/tmp/abs': [train.steps=1], ok: []}\n";
  const auto message =
      error_of([&] { train::read_experiment(dir + "/e.yaml"); }, core::ErrorClass::kConfig);
  CHECK_THAT(message, Catch::Contains("experiment.name: '../../outside' is not a plain name"));
  CHECK_THAT(message, Catch::Contains(
                          "experiment.variants./tmp/abs: variant name '/tmp/abs' is not a plain"));
  fs::remove_all(dir);
}

TEST_CASE("bad numeric input: each case has its own clear error", "[reliability]") {
  SECTION("NaN and Inf in a BVH file") {
    CHECK(error_of([] { io::parse_bvh(edit(kBvh, "6 7 8", "6 nan 8"), "n.bvh"); },
                   core::ErrorClass::kParse) == "n.bvh:15: frame 1: non-finite value 'nan'");
    CHECK(error_of([] { io::parse_bvh(edit(kBvh, "OFFSET 0 1 0", "OFFSET 0 inf 0"), "n.bvh"); },
                   core::ErrorClass::kParse) ==
          "n.bvh:8: non-finite value 'inf' in OFFSET of the End Site of joint 'Hips'");
    CHECK(error_of([] { io::parse_bvh(edit(kBvh, "4 5\n", "4 1e999\n"), "n.bvh"); },
                   core::ErrorClass::kParse) == "n.bvh:14: frame 0: non-finite value '1e999'");
  }
  SECTION("NaN and Inf in a curve file") {
    const std::string text =
        "{\"action\": \"a\", \"fps\": 24, \"frame_range\": [1, 3], \"fcurves\": [{\"data_path\": "
        "\"pose.bones[\\\"Hips\\\"].location\", \"array_index\": 0, \"extrapolation\": "
        "\"CONSTANT\", \"keyframes\": [{\"frame\": 1, \"value\": 1e999, \"interpolation\": "
        "\"LINEAR\", \"handle_left\": [0, 0], \"handle_right\": [2, 0]}]}]}";
    CHECK(error_of([&] { io::parse_curves(text, "c.keys.json"); }, core::ErrorClass::kParse) ==
          "c.keys.json:1: fcurves[0].keyframes[0].value: expected a finite number, got 1e999 "
          "(overflow)");
    CHECK_THAT(error_of([&] { io::parse_curves(edit(text, "1e999", "NaN"), "c.keys.json"); },
                        core::ErrorClass::kParse),
               Catch::StartsWith("c.keys.json:"));
  }
  SECTION("a zero-length clip") {
    const auto bvh = io::parse_bvh(
        edit(edit(kBvh, "Frames: 2", "Frames: 0"), "0 1 2 3 4 5\n6 7 8 9 10 11\n", ""),
        "empty.bvh");
    CHECK(error_of([&] { rig::clip_from_bvh(bvh, "empty.bvh"); }, core::ErrorClass::kData) ==
          "empty.bvh: clip has no frames");
  }
  SECTION("a clip shorter than the shortest window") {
    auto clips = tiny_clips();
    clips[2].pose = clips[2].pose.narrow(0, 0, 1);
    clips[2].discrete = clips[2].discrete.narrow(0, 0, 1);
    CHECK(error_of([&] { train::prepare_data(clips, 0.0, "", 0.0, 0, 16); },
                   core::ErrorClass::kData) ==
          "clip 'clip2' (clip2.bvh) has 1 frame: shorter than the shortest window (2 frames, a "
          "keypose at each end)");
  }
  SECTION("keyposes outside the clip") {
    CHECK(error_of(
              [] {
                rig::keymask_from_indices({0, 4, 12}, 10);
              },
              core::ErrorClass::kData) == "keypose 12 is outside the clip (frames 0 to 9)");
    CHECK(error_of(
              [] {
                rig::keymask_from_indices({-1, 4}, 10);
              },
              core::ErrorClass::kData) == "keypose -1 is outside the clip (frames 0 to 9)");
  }
}

TEST_CASE("the CLI exits with a distinct code per error class and alters no input",
          "[reliability]") {
  const auto dir = rel_temp_dir("cli");
  const std::string nan_bvh = dir + "/nan.bvh", empty_bvh = dir + "/empty.bvh";
  write_bytes(nan_bvh, edit(kBvh, "6 7 8", "6 nan 8"));
  write_bytes(empty_bvh,
              edit(edit(kBvh, "Frames: 2", "Frames: 0"), "0 1 2 3 4 5\n6 7 8 9 10 11\n", ""));
  const std::string bad_config = dir + "/bad.yaml";
  write_bytes(bad_config, "train: {steps: -5}\n");
  const std::string ckpt = save_tiny_checkpoint(dir + "/m.ckpt");
  std::string corrupt = bytes_of(ckpt);
  corrupt[corrupt.size() / 2] ^= 4;
  write_bytes(ckpt, corrupt);
  const auto snapshot = [&] {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(dir))
      files[e.path().string()] = bytes_of(e.path().string());
    return files;
  };
  const auto before = snapshot();
  CHECK(run_ais_quiet({"inspect", nan_bvh}) == 3);                        // parse
  CHECK(run_ais_quiet({"config", "show", bad_config}) == 4);              // config
  CHECK(run_ais_quiet({"inspect", empty_bvh}) == 5);                      // data
  CHECK(run_ais_quiet({"model", "summary", "--checkpoint", ckpt}) == 6);  // checkpoint
  CHECK(run_ais_quiet({"inspect", dir + "/missing.bvh"}) == 7);           // io
  {
    // usage: the run directory is in use (train() refuses before writing anything)
    fs::create_directories(dir + "/run");
    core::RunLock held(dir + "/run");
    write_bytes(dir + "/run.yaml",
                "name: r\ndata: {source: generated, generator: {hours: 0.002}}\n");
    CHECK(run_ais_quiet(
              {"train", "--config", dir + "/run.yaml", "--run-dir", dir + "/run", "-q"}) == 2);
    CHECK(!fs::exists(dir + "/run/last"));
  }
  for (const auto& [path, bytes] : before) CHECK(bytes_of(path) == bytes);
  fs::remove_all(dir);
}

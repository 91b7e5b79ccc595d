// ais eval: scores a model or a classical baseline on the keyframe-animation sets (STL1, NPSS)
// or on the LaFAN1 benchmark (L2P, L2Q, NPSS per gap), prints the paper-style table and writes
// JSON / CSV.
#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/data/dataset.h"
#include "aislib/eval/baselines.h"
#include "aislib/eval/evaluator.h"
#include "aislib/eval/lafan1.h"
#include "aislib/rig/clip.h"
#include "commands.h"

namespace ais {
namespace {

using aislib::core::Error;
using aislib::core::ErrorClass;
namespace eval = aislib::eval;
namespace rig = aislib::rig;
namespace data = aislib::data;

struct EvalArgs {
  std::string model;
  std::vector<std::string> sets;
  std::vector<std::string> data;
  double test_fraction = 0.05;
  uint64_t seed = 0;
  double ratio = 0.9;
  int64_t max_frames = 224;
  int64_t batch_size = 32;
  int threads = 0;
  std::vector<int64_t> gaps{5, 15, 30, 45};
  std::string json_path;
  std::string csv_path;
};

/// What is being evaluated.
struct ModelSpec {
  std::string label;
  std::string baseline;  ///< the baseline's name, or empty for a checkpoint
};

ModelSpec parse_model(const std::string& model) {
  const std::string prefix = "baseline:";
  if (model.rfind(prefix, 0) == 0) {
    ModelSpec spec{model, model.substr(prefix.size())};
    try {
      eval::make_baseline(spec.baseline);  // unknown names fail here with the list
    } catch (const std::invalid_argument& e) {
      throw Error(ErrorClass::kUsage, std::string("--model: ") + e.what());
    }
    return spec;
  }
  throw Error(ErrorClass::kUsage,
              "--model '" + model +
                  "': checkpoints need the models area (aislib::models), which this build does "
                  "not have yet; use baseline:NAME with NAME one of " +
                  fmt::format("{}", fmt::join(eval::baseline_names(), ", ")));
}

// --- keyframe-animation sets
// ----------------------------------------------------------------------

/// The held-out clips as evaluation sequences of at most max_frames frames, root-relative and
/// normalised with statistics of the training clips.
struct RigSet {
  rig::RigSchema schema;
  std::vector<eval::EvalSequence> sequences;
  int test_clips = 0;
};

/// Random keyposes with a masked-frame ratio r: K = max(2, round((1 - r) N)), 0 and N-1 plus
/// K-2 interior frames drawn without replacement.
std::vector<int64_t> random_keys(int64_t n, double ratio, std::mt19937_64& rng) {
  const int64_t k = std::max<int64_t>(2, std::llround((1 - ratio) * static_cast<double>(n)));
  std::vector<int64_t> interior;
  for (int64_t t = 1; t + 1 < n; ++t) interior.push_back(t);
  std::shuffle(interior.begin(), interior.end(), rng);
  std::vector<int64_t> keys{0, n - 1};
  keys.insert(keys.end(), interior.begin(),
              interior.begin() + std::min<int64_t>(k - 2, static_cast<int64_t>(interior.size())));
  std::sort(keys.begin(), keys.end());
  return keys;
}

RigSet build_rig_set(const std::string& set, const EvalArgs& args) {
  if (args.data.empty()) throw Error(ErrorClass::kUsage, "--set " + set + " needs --data PATHS");
  if (set == "algo") {
    throw Error(ErrorClass::kUsage,
                "--set algo needs the DBA schedule (aislib::schedules), which this build does not "
                "have yet; use --set rand or --set prod");
  }
  auto clips = data::load_clips(args.data);
  if (clips.size() < 2) throw aislib::core::DataError("evaluation needs at least 2 clips");
  for (const auto& c : clips) {
    const auto diff = c.schema.difference(clips.front().schema);
    if (!diff.empty()) {
      throw aislib::core::DataError("clip '" + c.name + "' has another rig than '" +
                                    clips.front().name + "': " + diff);
    }
  }
  const auto split = data::split_by_fraction(clips, args.test_fraction, args.seed);
  RigSet out;
  out.schema = clips.front().schema;
  const int root = clips.front().root_controller;
  std::vector<torch::Tensor> train;
  for (int i : split.train)
    train.push_back(rig::make_root_relative(clips[i].pose, out.schema, root));
  const auto normalizer = rig::Normalizer::fit(train, out.schema);
  std::mt19937_64 rng(args.seed);
  for (int i : split.test) {
    const auto& clip = clips[i];
    if (set == "prod" && clip.production_keys.empty()) {
      throw aislib::core::DataError("--set prod: clip '" + clip.name +
                                    "' has no production keyposes (use curve files)");
    }
    ++out.test_clips;
    const int64_t n = clip.num_frames();
    // Chunks of at most max_frames; a remainder shorter than 2 frames joins the previous chunk.
    for (int64_t start = 0; start < n - 1;) {
      int64_t len = std::min(args.max_frames, n - start);
      if (n - (start + len) < 2) len = n - start;
      auto pose = rig::make_root_relative(clip.pose.narrow(0, start, len), out.schema, root);
      eval::EvalSequence seq;
      seq.name = clip.name + "@" + std::to_string(start);
      seq.pose = normalizer.normalise(pose);
      if (set == "prod") {
        for (int64_t k : clip.production_keys) {
          if (k >= start && k < start + len) seq.keys.push_back(k - start);
        }
      } else {
        seq.keys = random_keys(len, args.ratio, rng);
      }
      out.sequences.push_back(std::move(seq));
      start += len;
    }
  }
  return out;
}

// --- output -------------------------------------------------------------------------------------

std::string set_title(const std::string& set) {
  static const std::map<std::string, std::string> titles{
      {"algo", "Algo. Set"}, {"rand", "Rand. Set"}, {"prod", "Prod. Set"}};
  return titles.at(set);
}

void print_rig_table(const std::string& label, const std::vector<std::string>& sets,
                     const std::map<std::string, eval::EvalScores>& scores) {
  std::string head1 = fmt::format("{:<28}", ""), head2 = fmt::format("{:<28}", "Model");
  for (const auto& s : sets) {
    head1 += fmt::format(" | {:^21}", set_title(s));
    head2 += fmt::format(" | {:>10} {:>10}", "STL1", "NPSS");
  }
  fmt::print("{}\n{}\n{}\n", head1, head2, std::string(head2.size(), '-'));
  std::string row = fmt::format("{:<28}", label);
  for (const auto& s : sets) {
    // NPSS of pose sequences is small (see docs/metrics.md): 4 significant digits.
    row += fmt::format(" | {:>10.4f} {:>10.4g}", scores.at(s).stl1, scores.at(s).npss);
  }
  fmt::print("{}\n", row);
  for (const auto& s : sets) {
    const auto& r = scores.at(s);
    fmt::print("  {}: {} sequences, {} frames, {} keyposes; plain L1 {:.3f}\n", set_title(s),
               r.sequences, r.frames, r.keyposes, r.l1);
  }
}

void print_lafan1_table(const std::string& label, const eval::Lafan1Benchmark& bench,
                        const std::vector<eval::Lafan1GapResult>& results) {
  std::string head1 = fmt::format("{:<28}", ""), head2 = fmt::format("{:<28}", "Model");
  const char* names[] = {"L2P", "L2Q", "NPSS"};
  for (const char* m : names) {
    head1 += fmt::format(" | {:^{}}", m, 9 * results.size() - 1);
    std::string gaps;
    for (const auto& r : results) gaps += fmt::format("{:>8} ", r.gap);
    head2 += " | " + gaps.substr(0, gaps.size() - 1);
  }
  fmt::print("{}\n{}\n{}\n", head1, head2, std::string(head2.size(), '-'));
  std::string row = fmt::format("{:<28}", label);
  for (int m = 0; m < 3; ++m) {
    std::string cells;
    for (const auto& r : results) {
      const double v = m == 0 ? r.l2p : m == 1 ? r.l2q : r.npss;
      cells += m == 2 ? fmt::format("{:>8.4f} ", v) : fmt::format("{:>8.3f} ", v);
    }
    row += " | " + cells.substr(0, cells.size() - 1);
  }
  fmt::print("{}\n", row);
  fmt::print("  LaFAN1: {} test windows (subject 5), statistics from {} training windows\n",
             bench.test.size(), bench.train_windows);
}

void run_eval(const EvalArgs& args) {
  const auto spec = parse_model(args.model);
  nlohmann::json report = {{"model", spec.label}};
  std::vector<std::string> csv{"set,metric,gap,value"};
  std::vector<std::string> rig_sets;
  bool lafan1 = false;
  for (const auto& s : args.sets) {
    if (s == "lafan1") {
      lafan1 = true;
    } else if (s == "algo" || s == "rand" || s == "prod") {
      rig_sets.push_back(s);
    } else {
      throw Error(ErrorClass::kUsage, "unknown set '" + s + "' (known: algo, rand, prod, lafan1)");
    }
  }
  if (!rig_sets.empty()) {
    std::map<std::string, eval::EvalScores> scores;
    const auto predictor = eval::make_baseline(spec.baseline);
    eval::EvalOptions options;
    options.batch_size = args.batch_size;
    options.num_threads = args.threads;
    for (const auto& s : rig_sets) {
      const auto set = build_rig_set(s, args);
      scores[s] = eval::evaluate_sequences(set.sequences, predictor, set.schema, options);
      const auto& r = scores[s];
      report["sets"][s] = {{"stl1", r.stl1},
                           {"npss", r.npss},
                           {"l1", r.l1},
                           {"sequences", r.sequences},
                           {"frames", r.frames},
                           {"keyposes", r.keyposes},
                           {"test_clips", set.test_clips}};
      csv.push_back(fmt::format("{},stl1,,{:.9g}", s, r.stl1));
      csv.push_back(fmt::format("{},npss,,{:.9g}", s, r.npss));
    }
    print_rig_table(spec.label, rig_sets, scores);
  }
  if (lafan1) {
    eval::Lafan1Options options;
    options.gaps = args.gaps;
    const std::string folder =
        args.data.empty() ? std::string("../shared/data/lafan1") : args.data[0];
    const auto bench = eval::load_lafan1(folder, options);
    // Zero-V and Interp are the benchmark's own quaternion baselines; the others run in pose space.
    eval::Lafan1Predictor predictor;
    if (spec.baseline == "zero_velocity" || spec.baseline == "step") {
      predictor = eval::lafan1_zero_velocity();
    } else if (spec.baseline == "slerp") {
      predictor = eval::lafan1_interp();
    } else {
      predictor = eval::lafan1_from_predictor(eval::make_baseline(spec.baseline),
                                              eval::lafan1_schema(bench.skeleton));
    }
    torch::NoGradGuard no_grad;
    const auto results = eval::evaluate_lafan1(bench, predictor);
    print_lafan1_table(spec.label, bench, results);
    auto& j = report["lafan1"];
    j["test_windows"] = bench.test.size();
    j["train_windows"] = bench.train_windows;
    for (const auto& r : results) {
      j["gaps"].push_back({{"gap", r.gap}, {"l2p", r.l2p}, {"l2q", r.l2q}, {"npss", r.npss}});
      csv.push_back(fmt::format("lafan1,l2p,{},{:.9g}", r.gap, r.l2p));
      csv.push_back(fmt::format("lafan1,l2q,{},{:.9g}", r.gap, r.l2q));
      csv.push_back(fmt::format("lafan1,npss,{},{:.9g}", r.gap, r.npss));
    }
  }
  if (!args.json_path.empty()) {
    std::ofstream out(args.json_path);
    if (!out) throw aislib::core::IoError("cannot write '" + args.json_path + "'");
    out << report.dump(2) << "\n";
  }
  if (!args.csv_path.empty()) {
    std::ofstream out(args.csv_path);
    if (!out) throw aislib::core::IoError("cannot write '" + args.csv_path + "'");
    for (const auto& line : csv) out << line << "\n";
  }
}

}  // namespace

void register_eval(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "eval",
      "Score a model or a baseline: STL1/NPSS on algo|rand|prod sets, L2P/L2Q/NPSS on LaFAN1");
  auto args = std::make_shared<EvalArgs>();
  cmd->add_option("--model", args->model,
                  "baseline:NAME (zero_velocity, step, linear, slerp, spline, spline_clamped)")
      ->required();
  cmd->add_option("--set", args->sets, "algo, rand, prod and/or lafan1 (repeat or comma-separate)")
      ->required()
      ->delimiter(',');
  cmd->add_option("--data", args->data,
                  "Clip files/folders/globs for algo|rand|prod; the LaFAN1 folder for lafan1 "
                  "(default ../shared/data/lafan1)");
  cmd->add_option("--test-fraction", args->test_fraction,
                  "Held-out fraction of the clips (by clip)")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the split and of the rand schedule")
      ->capture_default_str();
  cmd->add_option("--ratio", args->ratio, "rand: masked-frame ratio r")->capture_default_str();
  cmd->add_option("--max-frames", args->max_frames,
                  "Held-out clips are cut into sequences of at most this many frames")
      ->capture_default_str();
  cmd->add_option("--batch", args->batch_size, "Sequences per batch")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Torch threads (0 = all cores)")
      ->capture_default_str();
  cmd->add_option("--gaps", args->gaps, "lafan1: transition lengths")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--json", args->json_path, "Write the scores as JSON");
  cmd->add_option("--csv", args->csv_path, "Write the scores as CSV (set,metric,gap,value)");
  cmd->callback([args] { run_eval(*args); });
}

}  // namespace ais

// ais eval: scores a model or a classical baseline on the keyframe-animation sets (STL1, NPSS)
// or on the LaFAN1 benchmark (L2P, L2Q, NPSS per gap), prints the paper-style table and writes
// JSON / CSV.
#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/core/provenance.h"
#include "aislib/data/dataset.h"
#include "aislib/data/synthetic.h"
#include "aislib/eval/baselines.h"
#include "aislib/eval/evaluator.h"
#include "aislib/eval/lafan1.h"
#include "aislib/rig/clip.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/precision.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/zoo/zoo.h"
#include "commands.h"

namespace ais {
namespace {

using aislib::core::Error;
using aislib::core::ErrorClass;
namespace eval = aislib::eval;
namespace models = aislib::models;
namespace rig = aislib::rig;
namespace data = aislib::data;

struct EvalArgs {
  std::string model;
  std::vector<std::string> sets;
  std::vector<std::string> data;
  std::string normalizer;  ///< score in this checkpoint's normalised space (baselines)
  double test_fraction = 0.05;
  uint64_t seed = 0;
  double ratio = 0.9;
  int64_t max_frames = 0;       ///< 0 = whole clips, as the experiment runner scores them
  std::string loader = "auto";  ///< auto | synthetic | files
  uint64_t rand_seed = 1234;    ///< the experiment runner's default (train::EvalConfig::seed)
  int64_t batch_size = 32;
  int threads = 0;
  std::string precision = "fp32";
  std::vector<int64_t> gaps{5, 15, 30, 45};
  std::string json_path;
  std::string csv_path;
  std::string markdown_path;
};

/// The subject of --model; an unknown baseline is a usage error.
eval::EvalSubject make_subject(const std::string& model) {
  try {
    return eval::make_subject(model);
  } catch (const std::invalid_argument& e) {
    throw Error(ErrorClass::kUsage, std::string("--model: ") + e.what());
  }
}

// --- keyframe-animation sets
// ----------------------------------------------------------------------

/// Clips of the paths. With use_manifest, a folder holding a synthetic.json manifest is read as a
/// generated dataset (discrete attributes from the manifest, production keys = the true block
/// keys); otherwise every path goes through data::load_clips, as the trainer reads files.
std::vector<rig::Clip> load_dataset(const std::vector<std::string>& paths, bool use_manifest) {
  std::vector<rig::Clip> clips;
  std::vector<std::string> plain;
  for (const auto& p : paths) {
    if (use_manifest &&
        std::filesystem::is_regular_file(std::filesystem::path(p) / "synthetic.json")) {
      for (auto& c : data::read_synthetic_dataset(p).clips) clips.push_back(std::move(c));
    } else {
      plain.push_back(p);
    }
  }
  if (!plain.empty()) {
    for (auto& c : data::load_clips(plain)) clips.push_back(std::move(c));
  }
  return clips;
}

/// The first clip whose rig differs from `schema`, with the difference; empty when all match.
std::string rig_mismatch(const std::vector<rig::Clip>& clips, const rig::RigSchema& schema) {
  for (const auto& c : clips) {
    const auto diff = c.schema.difference(schema);
    if (!diff.empty()) return "clip '" + c.name + "': " + diff;
  }
  return "";
}

/// The held-out clips with their keyposes, and the space they are scored in.
struct RigData {
  std::vector<rig::Clip> clips;
  std::vector<int> held_out;
  rig::RigSchema schema;
  int root = -1;
  rig::Normalizer normalizer;
};

RigData prepare_rig_data(const EvalArgs& args, const eval::EvalSubject& subject) {
  if (args.data.empty()) throw Error(ErrorClass::kUsage, "--set algo|rand|prod needs --data PATHS");
  RigData out;
  out.clips = load_dataset(args.data, args.loader != "files");
  if (out.clips.size() < 2) throw aislib::core::DataError("evaluation needs at least 2 clips");
  out.schema = subject.schema ? *subject.schema : out.clips.front().schema;
  auto mismatch = rig_mismatch(out.clips, out.schema);
  if (!mismatch.empty() && subject.schema && args.loader == "auto") {
    // A model trained with data.source=files saw a generated folder as plain curve files.
    auto plain = load_dataset(args.data, false);
    if (rig_mismatch(plain, out.schema).empty()) {
      aislib::core::log_warn(
          "the model's rig matches the folder read as plain curve files, not as a generated "
          "dataset: reading it that way (production keys are then every keyed frame)");
      out.clips = std::move(plain);
      mismatch.clear();
    }
  }
  if (!mismatch.empty()) {
    throw aislib::core::DataError(std::string("the data does not have the ") +
                                  (subject.schema ? "model's" : "first clip's") +
                                  " rig: " + mismatch);
  }
  out.root = out.clips.front().root_controller;
  // --test-fraction 1: every clip is held out (a model scored on another dataset of its rig).
  data::Split split;
  if (args.test_fraction >= 1) {
    for (int i = 0; i < static_cast<int>(out.clips.size()); ++i) {
      split.test.push_back(i);
      split.train.push_back(i);  // only a baseline's statistics come from them then
    }
  } else {
    split = data::split_by_fraction(out.clips, args.test_fraction, args.seed);
  }
  out.held_out = split.test;
  if (out.held_out.empty()) throw aislib::core::DataError("the held-out split is empty");
  if (!args.normalizer.empty()) {
    auto ck = aislib::models::load_checkpoint(aislib::zoo::resolve(args.normalizer));
    if (!ck.normalizer)
      throw aislib::core::DataError("--normalizer " + args.normalizer +
                                    ": the checkpoint has no normalisation statistics");
    if (!(ck.schema == out.schema))
      throw aislib::core::DataError("--normalizer " + args.normalizer +
                                    ": another rig than the data's: " +
                                    ck.schema.difference(out.schema));
    out.normalizer = *ck.normalizer;
  } else if (subject.normalizer) {
    out.normalizer = *subject.normalizer;
  } else {
    std::vector<torch::Tensor> train;
    for (int i : split.train) {
      train.push_back(rig::make_root_relative(out.clips[i].pose, out.schema, out.root));
    }
    out.normalizer = rig::Normalizer::fit(train, out.schema);
  }
  return out;
}

/// One set's sequences: each held-out clip whole or, with max_frames > 0, cut into pieces of at
/// most max_frames frames (a remainder shorter than 2 frames joins the previous piece), each made
/// root-relative to its first frame and normalised; keyposes are the set's, restricted to the
/// piece.
std::vector<eval::EvalSequence> build_sequences(const RigData& rd, const std::string& set,
                                                const EvalArgs& args, std::string* schedule) {
  namespace sch = aislib::schedules;
  sch::EvalSetOptions options;
  options.ratio = args.ratio;
  options.seed = args.rand_seed;
  const auto es = sch::make_eval_set(sch::parse_eval_set_kind(set), rd.clips, rd.held_out,
                                     &rd.normalizer, options);
  *schedule = es.schedule;
  std::vector<eval::EvalSequence> out;
  for (size_t e = 0; e < es.clips.size(); ++e) {
    const auto& clip = rd.clips[es.clips[e]];
    const int64_t n = clip.num_frames();
    for (int64_t start = 0; start < n - 1;) {
      int64_t len = args.max_frames > 0 ? std::min(args.max_frames, n - start) : n - start;
      if (n - (start + len) < 2) len = n - start;
      auto pose = rig::make_root_relative(clip.pose.narrow(0, start, len), rd.schema, rd.root);
      eval::EvalSequence seq;
      seq.name = clip.name + "@" + std::to_string(start);
      seq.pose = rd.normalizer.normalise(pose);
      for (int64_t k : es.keys[e]) {
        if (k >= start && k < start + len) seq.keys.push_back(k - start);
      }
      out.push_back(std::move(seq));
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
                     const std::map<std::string, eval::EvalScores>& scores,
                     const rig::RigSchema& schema) {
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
    // One runaway controller would otherwise hide in the aggregate.
    const auto parts = eval::stl1_by_controller(r, schema);
    if (!parts.empty()) {
      fmt::print("    largest part of STL1: {} {:.4f} ({:.1f} %)\n", parts[0].controller,
                 parts[0].stl1, 100 * parts[0].share);
    }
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
  const auto started = std::chrono::steady_clock::now();
  auto provenance = aislib::core::start_provenance(command_line());
  const auto precision = models::resolve_precision(args.precision);
  const models::PrecisionGuard precision_guard(precision);
  const auto subject = make_subject(args.model);
  nlohmann::json report = {{"model", subject.label}, {"precision", models::precision_name(precision)}};
  std::vector<std::string> csv{"set,metric,gap,value"};
  // The markdown tables, as the documentation quotes them.
  std::string md;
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
    auto clock = std::chrono::steady_clock::now();
    auto seconds = [&clock] {
      const auto now = std::chrono::steady_clock::now();
      const double s = std::chrono::duration<double>(now - clock).count();
      clock = now;
      return s;
    };
    const auto rd = prepare_rig_data(args, subject);
    aislib::core::log_info("eval: {} clips loaded, {} held out, in {:.1f} s", rd.clips.size(),
                           rd.held_out.size(), seconds());
    std::map<std::string, eval::EvalScores> scores;
    eval::EvalOptions options;
    options.batch_size = args.batch_size;
    options.num_threads = args.threads;
    for (const auto& s : rig_sets) {
      std::string schedule;
      const auto sequences = build_sequences(rd, s, args, &schedule);
      const double t_set = seconds();
      scores[s] = eval::evaluate_sequences(sequences, subject.predictor, rd.schema, options);
      aislib::core::log_info("eval: {} set ({}) built in {:.1f} s, scored in {:.1f} s", s, schedule,
                             t_set, seconds());
      const auto& r = scores[s];
      nlohmann::json by_controller = nlohmann::json::array();
      for (const auto& c : eval::stl1_by_controller(r, rd.schema)) {
        by_controller.push_back(
            {{"controller", c.controller}, {"stl1", c.stl1}, {"share", c.share}});
      }
      report["sets"][s] = {{"stl1", r.stl1},           {"stl1_by_controller", by_controller},
                           {"npss", r.npss},           {"l1", r.l1},
                           {"sequences", r.sequences}, {"frames", r.frames},
                           {"keyposes", r.keyposes},   {"held_out_clips", rd.held_out.size()},
                           {"schedule", schedule}};
      csv.push_back(fmt::format("{},stl1,,{:.9g}", s, r.stl1));
      csv.push_back(fmt::format("{},npss,,{:.9g}", s, r.npss));
    }
    print_rig_table(subject.label, rig_sets, scores, rd.schema);
    md += "\n| Model |";
    std::string rule = "|---|";
    for (const auto& s : rig_sets) {
      md += " " + set_title(s) + " STL1 | " + set_title(s) + " NPSS |";
      rule += "---|---|";
    }
    md += "\n" + rule + "\n| " + subject.label + " |";
    for (const auto& s : rig_sets) md += fmt::format(" {:.4f} | {:.4g} |", scores[s].stl1, scores[s].npss);
    md += fmt::format("\n\n{} held-out clips of {} (split seed {}), D = {}.\n", rd.held_out.size(),
                      rd.clips.size(), args.seed, rd.schema.pose_dim());
    fmt::print("  {} held-out clips of {} (split seed {}), D = {}\n", rd.held_out.size(),
               rd.clips.size(), args.seed, rd.schema.pose_dim());
  }
  if (lafan1) {
    eval::Lafan1Options options;
    options.gaps = args.gaps;
    const std::string folder =
        args.data.empty() ? std::string("../shared/data/lafan1") : args.data[0];
    const auto bench = eval::load_lafan1(folder, options);
    const auto predictor = eval::lafan1_predictor(subject, bench.skeleton);
    torch::NoGradGuard no_grad;
    const auto results = eval::evaluate_lafan1(bench, predictor);
    print_lafan1_table(subject.label, bench, results);
    md += "\n| metric | Model |";
    std::string rule = "|---|---|";
    for (const auto& r : results) {
      md += fmt::format(" n = {} |", r.gap);
      rule += "---|";
    }
    md += "\n" + rule + "\n";
    for (int m = 0; m < 3; ++m) {
      md += std::string("| ") + (m == 0 ? "L2P" : m == 1 ? "L2Q" : "NPSS") + " | " + subject.label + " |";
      for (const auto& r : results) {
        md += m == 2 ? fmt::format(" {:.4f} |", r.npss) : fmt::format(" {:.3f} |", m == 0 ? r.l2p : r.l2q);
      }
      md += "\n";
    }
    md += fmt::format("\nLaFAN1: {} test windows (subject 5), statistics from {} training windows.\n",
                      bench.test.size(), bench.train_windows);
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
  provenance.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  provenance.load_end = aislib::core::machine_info().load1;
  report["provenance"] = {{"command", provenance.command},   {"revision", provenance.revision},
                          {"started", provenance.started},   {"machine", provenance.machine_start},
                          {"wall_seconds", provenance.wall_seconds}};
  if (!args.markdown_path.empty()) {
    std::ofstream out(args.markdown_path);
    if (!out) throw aislib::core::IoError("cannot write '" + args.markdown_path + "'");
    out << "### " << subject.label << "\n\n<!-- written by ais eval: do not edit by hand -->\n"
        << aislib::core::provenance_lines(provenance, "- ") << md;
  }
  if (!args.json_path.empty()) {
    std::ofstream out(args.json_path);
    if (!out) throw aislib::core::IoError("cannot write '" + args.json_path + "'");
    out << report.dump(2) << "\n";
  }
  if (!args.csv_path.empty()) {
    std::ofstream out(args.csv_path);
    if (!out) throw aislib::core::IoError("cannot write '" + args.csv_path + "'");
    out << aislib::core::provenance_lines(provenance, "# ");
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
                  "a checkpoint, zoo:NAME, or baseline:NAME (zero_velocity, step, linear, slerp, spline, spline_clamped, spline_incoming, spline_blender)")
      ->required();
  cmd->add_option("--set", args->sets, "algo, rand, prod and/or lafan1 (repeat or comma-separate)")
      ->required()
      ->delimiter(',');
  cmd->add_option("--data", args->data,
                  "Clip files/folders/globs for algo|rand|prod; the LaFAN1 folder for lafan1 "
                  "(default ../shared/data/lafan1)");
  cmd->add_option("--test-fraction", args->test_fraction,
                  "Held-out fraction of the clips (by clip); 1: every clip")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--normalizer", args->normalizer,
                  "Score in this checkpoint's (or zoo:NAME's) normalised space instead of "
                  "statistics fitted on the non-held-out clips: a baseline beside a model");
  cmd->add_option("--seed", args->seed, "Seed of the held-out split")->capture_default_str();
  cmd->add_option("--rand-seed", args->rand_seed, "Seed of the rand set's keyposes")
      ->capture_default_str();
  cmd->add_option("--loader", args->loader,
                  "auto: a folder with synthetic.json is a generated dataset (falls back to plain "
                  "curve files when a model's rig needs it); synthetic; files")
      ->check(CLI::IsMember({"auto", "synthetic", "files"}))
      ->capture_default_str();
  cmd->add_option("--ratio", args->ratio, "rand: masked-frame ratio r")->capture_default_str();
  cmd->add_option("--max-frames", args->max_frames,
                  "Cut held-out clips into sequences of at most this many frames (0: whole clips)")
      ->capture_default_str();
  cmd->add_option("--batch", args->batch_size, "Sequences per batch")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Torch threads (0 = all cores)")
      ->capture_default_str();
  cmd->add_option("--precision", args->precision,
                  "GEMM precision of the model: fp32, or bf16 operands with fp32 accumulation "
                  "(falls back to fp32, with a warning, on CPUs without avx512_bf16)")
      ->check(CLI::IsMember(models::precision_names()))
      ->capture_default_str();
  cmd->add_option("--gaps", args->gaps, "lafan1: transition lengths")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--json", args->json_path, "Write the scores as JSON");
  cmd->add_option("--csv", args->csv_path,
                  "Write the scores as CSV (set,metric,gap,value), after '# ' provenance lines");
  cmd->add_option("--markdown", args->markdown_path,
                  "Write the tables as markdown with their provenance (command, revision, machine)");
  cmd->callback([args] { run_eval(*args); });
}

}  // namespace ais

// ais schedule: the keyposes a schedule selects on clip files, and how they match the clips'
// production keys.
#include <fmt/format.h>

#include <filesystem>
#include <memory>

#include "aislib/core/error.h"
#include "aislib/data/dataset.h"
#include "aislib/data/synthetic.h"
#include "aislib/rig/clip.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/schedules/registry.h"
#include "commands.h"

namespace ais {
namespace {

namespace sch = aislib::schedules;

struct ScheduleArgs {
  std::vector<std::string> paths;
  std::string prefer = "auto";
  sch::ScheduleOptions schedule;
  uint64_t seed = 0;
  int64_t tolerance = 1;
  bool summary = false;
  bool stats = false;
};

/// Clips of the paths; a folder with a synthetic.json manifest is read as a generated dataset
/// (production keys = its true block keys).
std::vector<aislib::rig::Clip> load(const ScheduleArgs& args) {
  std::vector<aislib::rig::Clip> clips;
  std::vector<std::string> plain;
  for (const auto& p : args.paths) {
    if (std::filesystem::is_regular_file(std::filesystem::path(p) / "synthetic.json")) {
      auto ds = aislib::data::read_synthetic_dataset(p);
      for (auto& c : ds.clips) clips.push_back(std::move(c));
    } else {
      plain.push_back(p);
    }
  }
  if (!plain.empty()) {
    aislib::data::LoadOptions lo;
    lo.prefer = args.prefer;
    for (auto& c : aislib::data::load_clips(plain, lo)) clips.push_back(std::move(c));
  }
  if (clips.empty()) throw aislib::core::DataError("no clips found");
  return clips;
}

void run_schedule(const ScheduleArgs& args) {
  const auto schedule = sch::make_schedule(args.schedule);  // option errors before any loading
  const auto clips = load(args);
  bool shared = true;
  for (const auto& c : clips) shared = shared && c.schema == clips.front().schema;
  auto fit = [](const std::vector<const aislib::rig::Clip*>& group) {
    std::vector<torch::Tensor> poses;
    for (const auto* c : group) {
      poses.push_back(aislib::rig::make_root_relative(c->pose, c->schema, c->root_controller));
    }
    return aislib::rig::Normalizer::fit(poses, group.front()->schema);
  };
  aislib::rig::Normalizer common;
  if (shared) {
    std::vector<const aislib::rig::Clip*> all;
    for (const auto& c : clips) all.push_back(&c);
    common = fit(all);
  }
  fmt::print("schedule: {}\n", schedule->describe());
  fmt::print("pose space: {}\n",
             shared ? "normalised on all clips (one rig)" : "normalised per clip (several rigs)");
  sch::KeyMatch total;
  int64_t keys_total = 0, frames_total = 0;
  for (size_t i = 0; i < clips.size(); ++i) {
    const auto& c = clips[i];
    const auto norm = shared ? common : fit({&c});
    sch::Rng rng(sch::derive_seed(args.seed, i));
    const auto keys = schedule->select(sch::schedule_input(c, &norm), rng);
    keys_total += static_cast<int64_t>(keys.size());
    frames_total += c.num_frames();
    std::string line =
        fmt::format("{}: {} frames, {} keyposes", c.name, c.num_frames(), keys.size());
    if (!args.summary) line += fmt::format(": {}", fmt::join(keys, " "));
    fmt::print("{}\n", line);
    if (!c.production_keys.empty()) {
      const auto m = sch::match_keys(keys, c.production_keys, c.num_frames(), args.tolerance);
      total += m;
      fmt::print(
          "  vs {} production keys (±{} frame, first/last excluded): precision {:.3f} "
          "recall {:.3f}\n",
          m.reference, args.tolerance, m.precision(), m.recall());
    }
  }
  fmt::print("all: {} clips, {} frames, {} keyposes ({:.1f}% of frames)\n", clips.size(),
             frames_total, keys_total, 100.0 * keys_total / std::max<int64_t>(frames_total, 1));
  if (total.reference > 0) {
    fmt::print(
        "all vs production keys (±{} frame): precision {:.3f} recall {:.3f} ({} matched, {} "
        "keyposes, {} production keys)\n",
        args.tolerance, total.precision(), total.recall(), total.matched, total.predicted,
        total.reference);
  }
  if (args.stats) {
    if (!shared) throw aislib::core::DataError("--stats needs clips of one rig");
    fmt::print("style statistics against the production keys:\n{}",
               aislib::data::format_style_statistics(aislib::data::style_statistics(clips)));
  }
}

}  // namespace

void register_schedule(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "schedule", "Print the keyposes a schedule selects and precision/recall vs production keys");
  auto args = std::make_shared<ScheduleArgs>();
  cmd->add_option(
         "paths", args->paths,
         "Clip files, folders or globs; a folder with synthetic.json is a generated dataset")
      ->required();
  cmd->add_option("--schedule", args->schedule.name,
                  fmt::format("{}", fmt::join(sch::schedule_names(), " | ")))
      ->capture_default_str();
  cmd->add_option("--augmentation", args->schedule.augmentation, "Augmentation level 0..3")
      ->capture_default_str();
  cmd->add_option("--ratio", args->schedule.ratio, "random, random_gap: masked-frame ratio r")
      ->capture_default_str();
  cmd->add_option("--gap-probability", args->schedule.random_gap.probability,
                  "random_gap: share of sequences with one long gap")
      ->capture_default_str();
  cmd->add_option("--long-gap-min", args->schedule.random_gap.min_gap,
                  "random_gap: shortest long gap")
      ->capture_default_str();
  cmd->add_option("--long-gap-max", args->schedule.random_gap.max_gap,
                  "random_gap: longest long gap")
      ->capture_default_str();
  cmd->add_option("--interval", args->schedule.interval, "uniform: every k frames")
      ->capture_default_str();
  cmd->add_option("--gap", args->schedule.lafan1_gap, "lafan1: transition length (-1: fill)")
      ->capture_default_str();
  cmd->add_option("--context", args->schedule.lafan1_context, "lafan1: past context frames")
      ->capture_default_str();
  auto& dba = args->schedule.dba;
  cmd->add_option("--sigma0", dba.sigma0, "dba: finest scale (frames)")->capture_default_str();
  cmd->add_option("--num-scales", dba.num_scales, "dba: number of scales")->capture_default_str();
  cmd->add_option("--min-scales", dba.min_scales, "dba: persistence")->capture_default_str();
  cmd->add_option("--rest-threshold", dba.rest_threshold, "dba: rest speed / mean speed")
      ->capture_default_str();
  cmd->add_option("--min-hold", dba.min_hold, "dba: frames of a hold")->capture_default_str();
  cmd->add_option("--min-gap", dba.min_gap, "dba: frames between keyposes")->capture_default_str();
  cmd->add_option("--seed", args->seed, "RNG seed (random, augmentation)")->capture_default_str();
  cmd->add_option("--tolerance", args->tolerance, "Matching tolerance in frames")
      ->capture_default_str();
  cmd->add_option("--prefer", args->prefer, "auto | bvh | curves (X.bvh beside X.keys.json)")
      ->check(CLI::IsMember({"auto", "bvh", "curves"}))
      ->capture_default_str();
  cmd->add_flag("--summary", args->summary, "Counts only, no frame lists");
  cmd->add_flag("--stats", args->stats,
                "Style statistics (held frames, overshoot, gaps) against the production keys");
  cmd->callback([args] { run_schedule(*args); });
}

}  // namespace ais

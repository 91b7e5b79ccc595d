// ais generate: a synthetic production-style keyframe dataset (curve files + manifest).
#include <fmt/format.h>

#include <chrono>
#include <memory>

#include "aislib/core/error.h"
#include "aislib/data/synthetic.h"
#include "aislib/schedules/eval_sets.h"
#include "commands.h"

namespace ais {
namespace {

namespace data = aislib::data;
namespace sch = aislib::schedules;

struct GenerateArgs {
  double hours = 1.0;
  uint64_t seed = 0;
  std::string out;
  std::string style = "studio";
  data::SyntheticOptions options;
  int threads = 0;
  bool stats = false;
};

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void run_generate(GenerateArgs args) {
  if (args.out.empty() && !args.stats) {
    throw aislib::core::Error(aislib::core::ErrorClass::kUsage,
                              "nothing to do: give --out DIR, --stats, or both");
  }
  args.options.style = data::SyntheticStyle::preset(args.style);
  const data::SyntheticCharacter character(args.options);
  auto start = std::chrono::steady_clock::now();
  const auto clips = character.generate(args.hours, args.seed, args.threads);
  const double gen_seconds = seconds_since(start);
  int64_t frames = 0;
  for (const auto& c : clips) frames += c.clip.num_frames();
  fmt::print(
      "generated {} clips, {} frames ({:.2f} h at {:g} fps), D = {}, style {}, seed {} in "
      "{:.1f} s\n",
      clips.size(), frames, frames / args.options.fps / 3600.0, args.options.fps,
      character.schema().pose_dim(), args.style, args.seed, gen_seconds);
  if (!args.out.empty()) {
    start = std::chrono::steady_clock::now();
    data::write_synthetic_dataset(args.out, clips, args.options, args.seed, args.threads);
    fmt::print("wrote {} ({} curve files and synthetic.json) in {:.1f} s\n", args.out, clips.size(),
               seconds_since(start));
  }
  if (args.stats) {
    std::vector<aislib::rig::Clip> dense;
    std::vector<std::vector<int64_t>> all_keys;
    std::vector<torch::Tensor> relative;
    int64_t breakdowns = 0;
    for (const auto& c : clips) {
      dense.push_back(c.clip);
      all_keys.push_back(c.all_keys);
      breakdowns += static_cast<int64_t>(c.breakdown_keys.size());
      relative.push_back(
          aislib::rig::make_root_relative(c.clip.pose, c.clip.schema, c.clip.root_controller));
    }
    fmt::print("style statistics against the true block keys:\n{}",
               data::format_style_statistics(data::style_statistics(dense, all_keys)));
    fmt::print("  in-between keys (anticipation, breakdown, overshoot): {}\n", breakdowns);
    const auto norm = aislib::rig::Normalizer::fit(relative, character.schema());
    sch::KeyMatch m1, m2;
    for (const auto& c : clips) {
      const auto keys = sch::dba_keyposes(sch::schedule_input(c.clip, &norm).pose);
      m1 += sch::match_keys(keys, c.block_keys, c.clip.num_frames(), 1);
      m2 += sch::match_keys(keys, c.block_keys, c.clip.num_frames(), 2);
    }
    fmt::print(
        "DBA (defaults) vs true block keys: ±1 frame precision {:.3f} recall {:.3f}; ±2 "
        "frames precision {:.3f} recall {:.3f}\n",
        m1.precision(), m1.recall(), m2.precision(), m2.recall());
  }
}

}  // namespace

void register_generate(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "generate", "Generate a synthetic production-style keyframe dataset (curve files)");
  auto args = std::make_shared<GenerateArgs>();
  cmd->add_option("--hours", args->hours, "Hours of animation (at least)")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Dataset seed")->capture_default_str();
  cmd->add_option("--out", args->out, "Output folder (curve files + synthetic.json)");
  cmd->add_option("--style", args->style, "Character style preset")
      ->check(CLI::IsMember(data::SyntheticStyle::preset_names()))
      ->capture_default_str();
  cmd->add_option("--pose-dim", args->options.pose_dim, "D, the pose dimension (>= 45)")
      ->capture_default_str();
  cmd->add_option("--character-seed", args->options.character_seed, "The character (pose library)")
      ->capture_default_str();
  cmd->add_option("--fps", args->options.fps, "Frame rate")->capture_default_str();
  cmd->add_option("--min-frames", args->options.min_frames, "Shortest clip")->capture_default_str();
  cmd->add_option("--max-frames", args->options.max_frames, "Longest clip")->capture_default_str();
  cmd->add_option("--prefix", args->options.name_prefix, "Clip name prefix")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")
      ->capture_default_str();
  cmd->add_flag("--stats", args->stats,
                "Print style statistics and DBA precision/recall vs the true block keys");
  cmd->callback([args] { run_generate(*args); });
}

}  // namespace ais

// ais inspect: what is in a set of clip files.
#include <fmt/format.h>

#include <cstdio>
#include <set>

#include "aislib/core/error.h"
#include "aislib/data/dataset.h"
#include "commands.h"

namespace ais {
namespace {

struct Totals {
  int clips = 0;
  int64_t frames = 0;
  double seconds = 0;
  int64_t keys = 0;
  std::set<double> fps;
  std::set<int> joints, dims;
};

std::string set_str(const std::set<int>& s) {
  std::string out;
  for (int v : s) out += (out.empty() ? "" : "/") + std::to_string(v);
  return out.empty() ? "-" : out;
}
std::string set_str(const std::set<double>& s) {
  std::string out;
  for (double v : s) out += (out.empty() ? "" : "/") + fmt::format("{:g}", v);
  return out;
}

void print_totals(const std::string& label, const Totals& t) {
  fmt::print("{}: {} clips, {} frames, {:.1f} s, joints {}, D {}, fps {}{}\n", label, t.clips,
             fmt::group_digits(t.frames), t.seconds, set_str(t.joints), set_str(t.dims), set_str(t.fps),
             t.keys > 0 ? fmt::format(", {} keyposes", t.keys) : "");
}

void run_inspect(const std::vector<std::string>& paths, const std::string& prefer) {
  aislib::data::LoadOptions options;
  options.prefer = prefer;
  Totals all;
  std::vector<aislib::data::BadFile> failed;
  size_t files = 0;
  for (const auto& path : paths) {
    // A file that fails is reported with the others, not in place of them.
    auto loaded = aislib::data::load_clips_checked({path}, options);
    const auto& clips = loaded.clips;
    files += clips.size() + loaded.bad_files.size();
    Totals sub;
    fmt::print("{}\n", path);
    fmt::print("  {:<40} {:>8} {:>6} {:>9} {:>7} {:>12} {:>6} {:>9}\n", "clip", "frames", "fps", "duration",
               "joints", "controllers", "D", "keyposes");
    for (const auto& c : clips) {
      const int joints = c.skeleton ? static_cast<int>(c.skeleton->joint_names.size()) : 0;
      const double secs = static_cast<double>(c.num_frames()) / c.fps;
      fmt::print("  {:<40} {:>8} {:>6g} {:>8.1f}s {:>7} {:>12} {:>6} {:>9}\n", c.name, c.num_frames(), c.fps, secs,
                 joints ? std::to_string(joints) : "-", c.schema.controllers().size(), c.schema.pose_dim(),
                 c.production_keys.empty() ? "-" : std::to_string(c.production_keys.size()));
      for (Totals* t : {&sub, &all}) {
        t->clips++;
        t->frames += c.num_frames();
        t->seconds += secs;
        t->keys += static_cast<int64_t>(c.production_keys.size());
        t->fps.insert(c.fps);
        if (joints) t->joints.insert(joints);
        t->dims.insert(c.schema.pose_dim());
      }
    }
    print_totals("  total", sub);
    for (auto& bad : loaded.bad_files) {
      fmt::print("  failed: {}\n", bad.message());
      failed.push_back(std::move(bad));
    }
  }
  if (paths.size() > 1) print_totals("all", all);
  std::fflush(stdout);
  // The exit code is the error class of the first failure (3 for a malformed file).
  if (failed.size() == 1) std::rethrow_exception(failed.front().error);
  if (!failed.empty()) {
    throw aislib::core::Error(
        failed.front().error_class,
        fmt::format("{} of {} clip files failed (listed above); the first: {}", failed.size(),
                    files, failed.front().message()));
  }
}

}  // namespace

void register_inspect(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "inspect",
      "Print frames, fps, duration, joints, controllers, D and keyposes per clip; files "
      "that fail are listed and the exit code is the first one's error class");
  auto paths = std::make_shared<std::vector<std::string>>();
  auto prefer = std::make_shared<std::string>("auto");
  cmd->add_option("paths", *paths, "Clip files (*.bvh, *.keys.json), folders (searched recursively) or globs")
      ->required();
  cmd->add_option("--prefer", *prefer,
                  "When X.bvh and X.keys.json sit together: auto (curves, they carry keys), bvh or curves")
      ->check(CLI::IsMember({"auto", "bvh", "curves"}));
  cmd->callback([paths, prefer] { run_inspect(*paths, *prefer); });
}

}  // namespace ais

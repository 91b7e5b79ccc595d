#include "support_curves.h"

#include "support_files.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>

extern char** environ;

namespace aislib::testing {

int run_ais_captured(const std::vector<std::string>& args, std::string& output) {
  const auto path = (std::filesystem::temp_directory_path() /
                     ("aislib_ais_output_" + std::to_string(::getpid()) + ".txt"))
                        .string();
  const std::string binary = ais_binary();
  std::vector<std::string> full = {binary};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t child = 0;
  const int spawned = posix_spawn(&child, binary.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(spawned == 0);
  int status = 0;
  ::waitpid(child, &status, 0);
  std::ifstream in(path);
  output.assign(std::istreambuf_iterator<char>(in), {});
  std::filesystem::remove(path);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

io::CurveClip object_action(const std::string& name, int frames, double phase, bool object_euler) {
  io::CurveClip clip;
  clip.name = name;
  clip.source = name + ".keys.json";
  clip.source_blend = "rig.blend";
  clip.fps = 24;
  clip.frame_start = 0;
  clip.frame_end = frames - 1;
  const std::vector<double> key_frames = {0, 6, 13, 21, static_cast<double>(frames - 1)};
  // value(k) of one channel at its k-th key; flat handles a third of the way to the neighbours.
  auto add = [&](const std::string& path, int index, const std::optional<std::string>& group,
                 const std::function<double(double)>& value) {
    io::FCurve c;
    c.data_path = path;
    c.array_index = index;
    c.group = group;
    c.extrapolation = io::CurveExtrapolation::kConstant;
    for (size_t k = 0; k < key_frames.size(); ++k) {
      io::CurveKey key;
      key.frame = key_frames[k];
      key.value = value(key.frame);
      const double left = k > 0 ? (key.frame - key_frames[k - 1]) / 3 : 1;
      const double right = k + 1 < key_frames.size() ? (key_frames[k + 1] - key.frame) / 3 : 1;
      key.handle_left = {key.frame - left, key.value};
      key.handle_right = {key.frame + right, key.value};
      key.handle_left_type = key.handle_right_type = "AUTO_CLAMPED";
      key.easing = "AUTO";
      c.keys.push_back(key);
    }
    clip.curves.push_back(std::move(c));
  };
  const std::string object_group = "Object Transforms";
  for (int i = 0; i < 3; ++i) {
    add("location", i, object_group, [=](double f) {
      return (i + 1) * std::sin(phase + 0.15 * f + i) + (i == 0 ? 0.05 * f : 0);
    });
  }
  if (object_euler) {
    for (int i = 0; i < 3; ++i)
      add("rotation_euler", i, object_group,
          [=](double f) { return 0.6 * std::sin(phase + 0.1 * f + 2 * i); });
  } else {
    // A rotation about a turning axis, as the unit quaternion Blender keys.
    auto q = [=](double f, int i) {
      const double angle = 0.8 * std::sin(phase + 0.1 * f), ax = std::cos(0.05 * f),
                   az = std::sin(0.05 * f);
      const double axis[3] = {ax * 0.6, 0.8, az * 0.6};
      return i == 0 ? std::cos(angle / 2) : std::sin(angle / 2) * axis[i - 1];
    };
    for (int i = 0; i < 4; ++i)
      add("rotation_quaternion", i, object_group, [=](double f) { return q(f, i); });
  }
  for (int i = 0; i < 3; ++i)
    add("scale", i, object_group,
        [=](double f) { return 1 + 0.2 * std::sin(phase + 0.2 * f + i); });
  for (int i = 0; i < 3; ++i) {
    add("pose.bones[\"Hips\"].location", i, "Hips",
        [=](double f) { return 0.1 * std::cos(phase + 0.3 * f + i); });
  }
  for (int i = 0; i < 4; ++i) {
    add("pose.bones[\"Hips\"].rotation_quaternion", i, "Hips", [=](double f) {
      const double angle = 0.5 * std::sin(phase + 0.2 * f);
      return i == 0 ? std::cos(angle / 2) : (i == 3 ? std::sin(angle / 2) : 0.0);
    });
  }
  for (int i = 0; i < 3; ++i) {
    add("pose.bones[\"Spine\"].rotation_euler", i, std::nullopt,
        [=](double f) { return 0.3 * std::sin(phase + 0.25 * f + i); });
  }
  clip.key_frames = io::curve_key_frames(clip.curves, clip.frame_start);
  return clip;
}

}  // namespace aislib::testing

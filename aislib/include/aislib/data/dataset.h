#pragma once
// Loading clips from folders and globs, fixed-length windows and train/test splits.

#include <string>
#include <vector>

#include "aislib/rig/clip.h"

namespace aislib::data {

struct LoadOptions {
  /// For a folder holding both X.bvh and X.keys.json, which to read: "auto" takes curves when a
  /// clip has them (they carry production keys), "bvh" or "curves" forces one.
  std::string prefer = "auto";
  int num_threads = 0;  ///< 0 = hardware concurrency
};

/// Expands paths (files, folders searched recursively, or globs with * and ?) into clip files
/// (*.bvh, *.keys.json), sorted by path, and loads them in parallel.
std::vector<rig::Clip> load_clips(const std::vector<std::string>& paths,
                                  const LoadOptions& options = {});
std::vector<std::string> find_clip_files(const std::vector<std::string>& paths,
                                         const LoadOptions& options = {});
rig::Clip load_clip(const std::string& path);

struct Window {
  int clip = 0;       ///< index into the clip list
  int64_t start = 0;  ///< first frame
  int64_t length = 0;
};

/// Windows of `length` frames every `stride` frames, taken while start + length <= N (clips shorter
/// than the window give none). LaFAN1's benchmark uses start + length < N: pass strict_end=true.
std::vector<Window> make_windows(const std::vector<rig::Clip>& clips, int64_t length,
                                 int64_t stride, bool strict_end = false);

struct Split {
  std::vector<int> train;  ///< clip indices
  std::vector<int> test;
};

/// Clips whose name contains `test_pattern` go to the test set (e.g. "subject5" for LaFAN1).
Split split_by_pattern(const std::vector<rig::Clip>& clips, const std::string& test_pattern);
/// Deterministic split by clip: a hash of (seed, name) sends ~test_fraction of the clips to test.
Split split_by_fraction(const std::vector<rig::Clip>& clips, double test_fraction, uint64_t seed);

}  // namespace aislib::data

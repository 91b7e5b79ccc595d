#pragma once
// What each fuzz target does with one untrusted input, shared by the libFuzzer entry points
// (tests/fuzz/fuzz_<target>.cpp) and the Catch2 regression test (tests/cpp/test_reliability.cpp).
//
// Contract: bad input ends in a core::Error (ParseError, ConfigError, CheckpointError, ...), which
// the callers treat as the expected outcome. Anything else -- another exception type, a crash, a
// sanitizer report, a hang or an unbounded allocation -- is a bug. Inputs that parse are pushed
// further (written back and read again) so that the writers are fuzzed too, and a round trip that
// changes the value throws std::logic_error, which is a finding.

#include <torch/types.h>

#include <cstring>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

#include "aislib/config/reader.h"
#include "aislib/core/error.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "aislib/models/checkpoint.h"
#include "aislib/train/config.h"

namespace aislib::fuzz {

inline void require(bool ok, const char* what) {
  if (!ok) throw std::logic_error(std::string("fuzz property violated: ") + what);
}

/// BVH text: parsed under both frame-count policies; a parsed clip is written and read back.
inline void bvh(std::string_view bytes) {
  io::BvhReadOptions strict;
  strict.frame_count_policy = io::FrameCountPolicy::kStrict;
  try {
    io::parse_bvh(bytes, "fuzz.bvh", strict);
  } catch (const core::Error&) {
  }
  const io::BvhClip clip = io::parse_bvh(bytes, "fuzz.bvh");
  const io::BvhClip again = io::parse_bvh(io::format_bvh(clip), "again.bvh", strict);
  require(again.joints.size() == clip.joints.size(), "BVH round trip keeps the joints");
  require(again.num_frames == clip.num_frames, "BVH round trip keeps the frame count");
  require(again.motion.size() == clip.motion.size(), "BVH round trip keeps the motion size");
  for (size_t j = 0; j < clip.joints.size(); ++j) {
    require(again.joints[j].name == clip.joints[j].name, "BVH round trip keeps joint names");
    require(again.joints[j].parent == clip.joints[j].parent, "BVH round trip keeps parents");
    require(again.joints[j].channels == clip.joints[j].channels, "BVH round trip keeps channels");
  }
}

/// Curve JSON: parsed, every curve sampled over the frame range, written and read back.
inline void curves(std::string_view bytes) {
  const io::CurveClip clip = io::parse_curves(std::string(bytes), "fuzz.keys.json");
  // Sampling is bounded by the reader's frame-range limit; cap the work per input anyway so
  // that many curves times a long range cannot turn into a timeout.
  if (static_cast<double>(clip.curves.size()) * clip.num_frames() <= 2e6) io::sample_clip(clip);
  const io::CurveClip again = io::parse_curves(io::format_curves(clip), clip.source);
  require(again == clip, "curve round trip keeps every field");
}

/// YAML run config: parsed, validated, resolved to JSON and read back from that JSON.
inline void config(std::string_view bytes) {
  auto doc = config::Document::from_string(std::string(bytes), "fuzz.yaml");
  doc.dump();
  const train::RunConfig run = train::read_run_config(doc, {"experiment"});
  const nlohmann::json resolved = train::to_json(run);
  const auto again = train::read_run_config(
      config::Document::from_string(resolved.dump(), "resolved.json"), {"experiment"});
  require(train::to_json(again) == resolved, "config resolve round trip is stable");
}

/// Checkpoint bytes: loaded as they are (the checksum rejects almost every mutation), then again
/// with the size field and the checksum repaired, so that mutations reach the header, the stored
/// config and the tensor table.
inline void checkpoint(std::string_view bytes) {
  try {
    models::load_checkpoint_bytes(std::string(bytes), "fuzz.ckpt");
  } catch (const core::Error&) {
  }
  if (bytes.size() < 40 || std::memcmp(bytes.data(), "AISLIBCK", 8) != 0) return;
  std::string fixed(bytes);
  const uint64_t total = fixed.size();
  std::memcpy(&fixed[24], &total, 8);
  const uint64_t sum = models::fnv1a64(fixed.data(), fixed.size() - 8);
  std::memcpy(&fixed[fixed.size() - 8], &sum, 8);
  models::load_checkpoint_bytes(std::move(fixed), "fuzz.ckpt");
}

/// The targets by name (scripts/fuzz.sh and the regression folders use these names).
inline const std::map<std::string, std::function<void(std::string_view)>>& targets() {
  static const std::map<std::string, std::function<void(std::string_view)>> all = {
      {"bvh", bvh}, {"curves", curves}, {"config", config}, {"checkpoint", checkpoint}};
  return all;
}

/// Runs one input: true when it was accepted, false on a clean core::Error. Anything else
/// propagates (the fuzzer reports it as a crash; the regression test fails).
inline bool run_one(const std::string& target, std::string_view bytes) {
  try {
    targets().at(target)(bytes);
    return true;
  } catch (const core::Error&) {
    return false;
  }
}

}  // namespace aislib::fuzz

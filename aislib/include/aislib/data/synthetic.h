#pragma once
// The production-style keyframe animation generator: the in-house stand-in for the paper's
// proprietary studio data (one character, 24 fps, D = 596, held poses, snappy transitions,
// anticipation, overshoot, breakdowns), with the one thing studio data lacks: the true block
// keyposes. Conventions, the rig, the style parameters and the curve naming: docs/synthetic.md.
//
// Every clip is made as Blender F-curves first (block keys plus in-between keys with explicit
// BEZIER / LINEAR / CONSTANT segments and handles); its dense sequence is the evaluation of those
// curves, so a dataset written with io::write_curves and read back gives the same poses.

#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "aislib/io/curves.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/schema.h"

namespace aislib::data {

/// How a character is animated. Frames are frames at the clip rate (defaults chosen for 24 fps);
/// amounts are fractions of the move (the difference between two block poses) or of each
/// controller's range. Every default is documented in docs/synthetic.md.
struct SyntheticStyle {
  // --- blocking ---
  int64_t gap_min = 5;  ///< most block gaps are uniform in [gap_min, gap_max] frames
  int64_t gap_max = 10;
  double long_gap_prob = 0.15;  ///< else a long gap: gap_max + 1 + exponential(long_gap_mean)
  double long_gap_mean = 8;
  int64_t gap_limit = 48;          ///< no block gap is longer
  double hold_prob = 0.6;          ///< an arrived pose is held until a second block key
  double hold_scale = 1.0;         ///< hold gaps are drawn like block gaps, times this
  double hold_drift = 0.02;        ///< moving hold: the held pose drifts by this fraction of ranges
  double pose_variation = 0.15;    ///< noise around the library pose, fraction of each range
  double partial_move_prob = 0.3;  ///< a move changes only some body parts (a gesture)
  double travel_prob = 0.35;       ///< a move displaces the root
  double turn_prob = 0.25;         ///< a move turns the root
  // --- in-betweening ---
  double snappiness = 0.7;  ///< 0..1: block keys ease with handles 1/3 .. 1/2 of their segments
  double large_move = 0.4;  ///< RMS of the body's move in half-ranges above which a move is large
  double anticipation_prob = 0.5;  ///< per large move
  double anticipation = 0.15;      ///< backwards, fraction of the move
  double overshoot_prob = 0.6;     ///< per large move
  double overshoot = 0.12;         ///< past the target, fraction of the move
  int64_t settle_min = 2;          ///< frames from the overshoot key to the block key
  int64_t settle_max = 4;
  double breakdown_prob = 0.7;  ///< per transition of at least breakdown_min_gap frames
  int64_t breakdown_min_gap = 8;
  double breakdown_arc = 0.15;  ///< off-line offset of the breakdown, fraction of the move
  double overlap = 0.6;         ///< scale of the per-part delays (follow-through)
  // --- tangents ---
  double linear_curve_prob = 0.08;    ///< an attribute keyed LINEAR throughout
  double constant_curve_prob = 0.02;  ///< an attribute keyed stepped (CONSTANT) throughout
  double linear_key_prob = 0.05;      ///< in a Bézier attribute, a key whose segment is LINEAR
  // --- parts that change less often, discrete attributes ---
  double finger_change_prob = 0.5;  ///< per hand per block pose
  double face_change_prob = 0.6;    ///< per block pose
  double slider_change_prob = 0.3;  ///< per facial slider when the face changes
  double ik_switch_prob = 0.05;     ///< per limb per block pose: FK/IK switch flips
  double face_switch_prob = 0.3;    ///< per block pose: the mouth selector changes

  /// "studio" (the defaults) and "snappy" (a second character: snappier, longer holds, more
  /// overshoot and overlap). Unknown names throw core::Error (kConfig) listing the known ones.
  static SyntheticStyle preset(const std::string& name);
  static std::vector<std::string> preset_names();
  void validate(std::vector<std::string>& errors) const;
  nlohmann::json to_json() const;
  static SyntheticStyle from_json(const nlohmann::json& j);  ///< missing fields keep defaults
};

struct SyntheticOptions {
  /// D, the continuous pose dimension, exactly (>= 45: the core body). Controllers are added in
  /// priority order (body, limbs, IK targets, scales, fingers, face, secondary chains) while they
  /// fit; facial sliders fill the rest.
  int pose_dim = 596;
  double fps = 24;
  int64_t min_frames = 240;  ///< clip lengths are drawn uniformly in [min_frames, max_frames]
  int64_t max_frames = 960;
  int library_size = 32;        ///< semantic poses in the character's pose library
  uint64_t character_seed = 1;  ///< the character (its pose library), independent of clip seeds
  std::string name_prefix = "synth";  ///< clip i is named "<prefix>_<iiiii>"
  SyntheticStyle style;

  /// Throws core::Error (kConfig) listing every invalid field.
  void validate() const;
  nlohmann::json to_json() const;
  static SyntheticOptions from_json(const nlohmann::json& j);
};

struct SyntheticClip {
  /// Dense sequence = the evaluation of `curves`; production_keys = block_keys.
  rig::Clip clip;
  /// Block and in-between keys as F-curves (continuous and discrete attributes).
  io::CurveClip curves;
  std::vector<int64_t> block_keys;      ///< the true block keyposes, with 0 and N-1
  std::vector<int64_t> breakdown_keys;  ///< in-between keys (anticipation, breakdown, overshoot)
  std::vector<int64_t> all_keys;        ///< every keyed frame (curves.key_frames)
};

class SyntheticCharacter {
 public:
  explicit SyntheticCharacter(SyntheticOptions options = {});

  const SyntheticOptions& options() const;
  /// The rig, laid out as rig::clip_from_curves lays out curve files (controllers sorted by name,
  /// attributes translation, rotation, scale, then custom properties by name).
  const rig::RigSchema& schema() const;
  int root_controller() const;  ///< index of "Root"

  /// One clip; target_frames = 0 draws its length from [min_frames, max_frames]. The clip ends on
  /// its first block key at or after target_frames - 1. Same (seed, target) -> identical clip.
  SyntheticClip generate_clip(const std::string& name, uint64_t seed,
                              int64_t target_frames = 0) const;
  /// Clips until their lengths add up to at least hours of animation. Clip lengths come from
  /// `seed`, clip i from schedules::derive_seed(seed, i); threads only share the work, so the
  /// result does not depend on num_threads (0 = hardware concurrency).
  std::vector<SyntheticClip> generate(double hours, uint64_t seed, int num_threads = 0) const;

  struct Impl;  ///< opaque: the rig tables and the pose library (synthetic.cpp)

 private:
  std::shared_ptr<const Impl> impl_;
};

/// The dense clip of generator curves: continuous attributes through rig::clip_from_curves laid
/// out on `schema`; custom properties that are discrete in `schema` are evaluated and rounded into
/// clip.discrete. production_keys = the curves' key frames; root_controller = "Root" if present.
rig::Clip synthetic_clip_from_curves(const io::CurveClip& curves, const rig::RigSchema& schema);

// --- datasets on disk (synthetic_io.cpp) ---

/// Writes DIR/<clip>.keys.json for every clip and DIR/synthetic.json: the options, the seed, the
/// rig schema and, per clip, its file, frame count and true block keys (which curve files cannot
/// hold: their key frames are all keys). Creates DIR. Clips are written in parallel.
void write_synthetic_dataset(const std::string& dir, const std::vector<SyntheticClip>& clips,
                             const SyntheticOptions& options, uint64_t seed, int num_threads = 0);

struct SyntheticDataset {
  SyntheticOptions options;
  uint64_t seed = 0;
  rig::RigSchema schema;
  /// Read with io::read_curves + synthetic_clip_from_curves; production_keys = true block keys.
  std::vector<rig::Clip> clips;
  std::vector<std::vector<int64_t>> all_keys;  ///< per clip, every keyed frame of its file
};

/// Reads a dataset written by write_synthetic_dataset. Throws IoError / DataError naming the file.
SyntheticDataset read_synthetic_dataset(const std::string& dir, int num_threads = 0);

// --- style statistics (synthetic_stats.cpp) ---

struct StyleStatistics {
  int64_t clips = 0;
  int64_t frames = 0;
  int64_t block_keys = 0;     ///< summed over clips, with each clip's first and last frame
  double mean_block_gap = 0;  ///< frames between consecutive block keys
  double gap_5_10_share = 0;  ///< share of block gaps of 5..10 frames
  double held_fraction = 0;   ///< frames whose pose speed <= held_threshold x mean speed
  double outside_frames = 0;  ///< share of in-between frames with some slot outside [prev, next]
  double outside_values = 0;  ///< share of in-between (frame, slot) values outside
  double keys_per_block_key = 0;  ///< all keyed frames / block keys (when all_keys are given)
};

struct StyleStatisticsOptions {
  double held_threshold = 0.05;  ///< relative to the mean pose speed of the data
  /// A value is outside when it leaves [min, max] of its surrounding keys by more than this, in
  /// normalised pose units (translations/scales over 3 std, rotations 6D).
  double outside_tolerance = 1e-3;
};

/// Statistics of clips against their keys (production_keys, the block keys of generated clips).
/// Speeds and ranges are measured in the normalised pose space (rig::Normalizer fitted on the
/// clips themselves, root made relative to each clip's first frame).
StyleStatistics style_statistics(const std::vector<rig::Clip>& clips,
                                 const std::vector<std::vector<int64_t>>& all_keys = {},
                                 const StyleStatisticsOptions& options = {});

/// Multi-line human-readable report of the statistics (used by the CLI).
std::string format_style_statistics(const StyleStatistics& stats,
                                    const StyleStatisticsOptions& options = {});

}  // namespace aislib::data

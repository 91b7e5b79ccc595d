#pragma once
// In-betweening for animators (docs/infer.md): a trained checkpoint, a clip and its keyposes in,
// the dense animation out. Input keyposes are kept exactly, discrete attributes are held from the
// last keypose, and a retake adds corrected frames as extra keyposes (optionally changing only
// the two segments next to each new key).

#include <torch/types.h>

#include <optional>
#include <string>
#include <vector>

#include "aislib/models/checkpoint.h"
#include "aislib/rig/clip.h"

namespace aislib::infer {

/// Throws core::DataError unless there are at least 2 keys, strictly increasing, inside
/// [0, num_frames-1]. Messages: "need at least 2 keyposes, got K", "keyposes must be sorted and
/// unique: K after K' ", "keypose K is out of range [0, N-1]".
void validate_keys(const std::vector<int64_t>& keys, int64_t num_frames);

/// "0,12,20" (commas and/or whitespace). Throws core::Error (kUsage) on anything but integers.
std::vector<int64_t> parse_key_list(const std::string& text);
/// A text file of frame numbers separated by commas, whitespace or newlines; '#' starts a comment.
std::vector<int64_t> read_key_file(const std::string& path);

/// "the input has 53 controllers, the checkpoint 54; the first that differs: 'C', the input's
/// controller 7, which the checkpoint's rig lacks": both rigs' sizes and the first controller
/// that differs (one rig lacks it; else another at its position; else other attributes).
std::string rig_counts(const rig::RigSchema& input, const rig::RigSchema& model);

/// Throws core::DataError "the rig does not match the checkpoint's schema: missing controllers:
/// A, B; extra controllers: C (rig_counts)" (then attribute differences) unless the schemas are
/// equal.
void check_rig(const rig::RigSchema& clip_schema, const rig::RigSchema& model_schema);

struct InferResult {
  /// The dense animation: a copy of the input clip (skeleton, name, fps) whose pose is the
  /// prediction (unnormalised, valid rotations) with the input keyposes copied exactly, and whose
  /// discrete attributes are held from the last keypose. Frames before the first / after the last
  /// keypose hold that keypose (constant extrapolation).
  rig::Clip clip;
  std::vector<int64_t> keys;  ///< the keyposes used, sorted
  /// The AIS head's α and β [N, D] (0 outside the keypose span; undefined for heads without them).
  torch::Tensor alpha;
  torch::Tensor beta;
  double seconds = 0;  ///< wall time of the model call(s)
};

/// An animator-corrected frame: its pose in the clip's units (6D rotations) and, optionally, its
/// discrete attributes.
struct Fix {
  int64_t frame = 0;
  torch::Tensor pose;      ///< [D]
  torch::Tensor discrete;  ///< [M] int64, or undefined to keep the clip's value at that frame
};

/// Which frames a retake with locality may change (docs/infer.md): for every fixed frame f with
/// neighbours l < f < r in the new key set, the frames of the open interval (l, r) — the two
/// segments next to f. A fix before the first key opens (-1, r), after the last (l, N). Returned
/// as merged, sorted half-open ranges [first, last) of frames.
std::vector<std::pair<int64_t, int64_t>> retake_segments(const std::vector<int64_t>& new_keys,
                                                         const std::vector<int64_t>& fixed_frames,
                                                         int64_t num_frames);

/// Windows of the keypose span that the model sees separately (docs/infer.md): consecutive
/// [first, last] frame ranges that start and end on keyposes, share their boundary keys, and are
/// at most `window` frames long unless a single gap is longer. window <= 0: one window, the whole
/// span.
std::vector<std::pair<int64_t, int64_t>> inference_windows(const std::vector<int64_t>& keys,
                                                           int64_t window);

/// The training window of the run a checkpoint belongs to: data.window of the config.json in
/// the checkpoint's folder or one of its two parents (a run directory); 0 when there is none.
int64_t run_training_window(const std::string& checkpoint_path);

class Inbetweener {
 public:
  /// Loads the checkpoint (models::load_checkpoint). A checkpoint without normalisation
  /// statistics is used in raw pose space.
  explicit Inbetweener(const std::string& checkpoint_path);
  explicit Inbetweener(models::Checkpoint checkpoint);

  /// Frames per model window (inference_windows); 0 (default) = the whole keypose span. Training
  /// windows are short (64 frames by default) and the root is made relative to each window's first
  /// frame, so long clips are best in-betweened in windows of about the training length.
  void set_window(int64_t window) { window_ = window; }
  int64_t window() const { return window_; }

  const rig::RigSchema& schema() const { return checkpoint_.schema; }
  const models::Checkpoint& checkpoint() const { return checkpoint_; }
  /// The head's registry name ("ais", "direct", ...).
  std::string head_name() const;

  /// In-betweens `clip` (which must be in the checkpoint's rig: check_rig) from its poses at
  /// `keys` (validate_keys); the other frames of the clip are never read. The windows run as one
  /// padded batch.
  InferResult infer(const rig::Clip& clip, const std::vector<int64_t>& keys) const;

  /// The retake loop: the fixes become extra keyposes (their poses replace the clip's at those
  /// frames) and the clip is in-betweened again. With `locality`, every frame outside
  /// retake_segments(new keys, fixed frames) is copied from `previous` unchanged.
  InferResult retake(const rig::Clip& clip, const InferResult& previous,
                     const std::vector<Fix>& fixes, bool locality) const;

 private:
  models::Checkpoint checkpoint_;
  int64_t window_ = 0;
};

/// Frames whose mean β over the pose dimensions exceeds `threshold` (the model synthesises more
/// than it interpolates there), plus the keyposes; sorted. Throws DataError when `result` has no β.
std::vector<int64_t> synthesis_frames(const InferResult& result, double threshold = 0.5);

}  // namespace aislib::infer

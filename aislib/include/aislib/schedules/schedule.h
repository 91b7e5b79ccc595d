#pragma once
// The keypose schedule interface (paper, "Input Keypose Selection"): a schedule maps a dense
// sequence p_0..p_{N-1} (and an RNG) to the input keypose indices I = {k_0 = 0, ..., k_{K-1} =
// N-1}, sorted and unique. Concrete schedules: dba.h, augmentation.h, random.h, uniform.h,
// lafan1.h, production.h; the registry that builds them by name: registry.h.

#include <torch/types.h>

#include <memory>
#include <string>
#include <vector>

#include "aislib/schedules/rng.h"

namespace aislib::rig {
struct Clip;
}

namespace aislib::schedules {

/// What a schedule sees of one sequence. Only what a schedule needs must be set: DBA needs pose
/// or features, `production` needs clip, the others only the number of frames.
struct ScheduleInput {
  /// [N, D] dense pose sequence, in the space where DBA measures motion speed (for rigs: the
  /// normalised pose space, see schedules/eval_sets.h schedule_input()).
  torch::Tensor pose;
  /// Optional [N, F] per-frame features that replace `pose` for the speed (joint positions for
  /// skeleton clips).
  torch::Tensor features;
  /// Optional, not owned: the clip, for its production keys.
  const rig::Clip* clip = nullptr;
  /// Used only when pose, features and clip are all unset (schedules that need only N).
  int64_t frames = 0;

  /// N: from features, else pose, else clip, else `frames`.
  int64_t num_frames() const;
  /// The tensor DBA measures speed on: features when defined, else pose. Throws DataError if
  /// neither is set.
  const torch::Tensor& speed_features() const;
};

class Schedule {
 public:
  virtual ~Schedule() = default;
  /// The registry name ("dba", "random", ...).
  virtual std::string name() const = 0;
  /// One line with the name and every option value, for logs and reports.
  virtual std::string describe() const = 0;
  /// True when select() ignores the RNG (the result may then be cached per sequence).
  virtual bool deterministic() const = 0;
  /// Sorted, unique keypose indices in [0, N-1] that include 0 and N-1. Throws DataError when
  /// N < 2 or when the input lacks what the schedule needs.
  virtual std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const = 0;
  /// True when the sequence ends at the last keypose: frames after it are dropped (the
  /// `transition` schedule's layout has no future). select() then need not return N-1.
  virtual bool truncates() const { return false; }
};

using SchedulePtr = std::shared_ptr<const Schedule>;

/// Sorts, removes duplicates and out-of-range indices, and adds 0 and N-1.
std::vector<int64_t> finalize_keys(std::vector<int64_t> keys, int64_t num_frames);

/// Throws DataError unless keys are sorted, unique, inside [0, N-1] and include 0 and N-1.
void check_keys(const std::vector<int64_t>& keys, int64_t num_frames);

/// Precision and recall of predicted keyposes against reference keyposes within a tolerance.
struct KeyMatch {
  int64_t predicted = 0;  ///< number of predicted keys counted
  int64_t reference = 0;  ///< number of reference keys counted
  int64_t matched = 0;    ///< one-to-one matched pairs with |p - r| <= tolerance
  double precision() const { return predicted ? static_cast<double>(matched) / predicted : 1.0; }
  double recall() const { return reference ? static_cast<double>(matched) / reference : 1.0; }
  KeyMatch& operator+=(const KeyMatch& other);
};

/// One-to-one matching in time order (each key is used at most once; greedy left to right, which
/// is optimal for intervals on a line). With exclude_endpoints, frames 0 and N-1 are left out of
/// both sets: every schedule contains them, so they would only inflate the figures.
KeyMatch match_keys(const std::vector<int64_t>& predicted, const std::vector<int64_t>& reference,
                    int64_t num_frames, int64_t tolerance = 1, bool exclude_endpoints = true);

}  // namespace aislib::schedules

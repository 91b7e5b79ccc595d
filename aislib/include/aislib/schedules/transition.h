#pragma once
// `transition`: the LaFAN1 benchmark's layout as a training schedule (Harvey et al. 2020;
// Δ-Interpolator and Qin et al. train this way). Frames 0..C-1 are past context (all keyposes),
// a transition length n is drawn from [min_gap, max_gap], frame C+n is the target keyframe, and
// the sequence ends there: frames after C+n are dropped (Schedule::truncates), so training sees
// exactly what the benchmark's queries hold (past, gap, target; no future).

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

struct TransitionOptions {
  int64_t context = 10;  ///< past context frames C
  int64_t min_gap = 5;   ///< shortest transition n
  int64_t max_gap = 45;  ///< longest transition n (clipped to N - C - 1 on shorter sequences)
  /// "uniform": every n equally likely; "inverse": P(n) ∝ 1/n (Δ-Interpolator's sampling,
  /// more short gaps).
  std::string weighting = "uniform";
};

/// Appends to `errors` what is wrong with a gap range: min_gap >= 1, max_gap >= min_gap, weighting
/// "uniform" or "inverse" ("<prefix>.min_gap must be >= 1 (got 0)").
void check_gap_range(const std::string& prefix, int64_t min_gap, int64_t max_gap, const std::string& weighting,
                     std::vector<std::string>& errors);

/// A gap length n in [lo, hi] (lo <= hi): every n equally likely for "uniform", P(n) ∝ 1/n for
/// "inverse". Shared by `transition` and `random_gap`.
int64_t sample_gap(int64_t lo, int64_t hi, const std::string& weighting, Rng& rng);

/// Draws n and returns {0, ..., C-1, C+n}. Throws DataError when N < C + 2 (no room for a
/// transition of one frame and its target).
std::vector<int64_t> transition_keys(int64_t num_frames, const TransitionOptions& options, Rng& rng);

class TransitionSchedule : public Schedule {
 public:
  explicit TransitionSchedule(TransitionOptions options);
  std::string name() const override { return "transition"; }
  std::string describe() const override;
  bool deterministic() const override { return false; }
  bool truncates() const override { return true; }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;

 private:
  TransitionOptions options_;
};

}  // namespace aislib::schedules

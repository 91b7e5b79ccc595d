#pragma once
// `random_gap`: random keyposes (masked ratio r, as `random`) and, in a share of the sequences,
// one long gap of n missing frames at a random place. i.i.d. random keys almost never leave a
// long gap (r = 0.8: a run of 30 missing frames has probability 0.8^30 ≈ 1e-3 per key), yet the
// LaFAN1 queries hold gaps of 30 and 45 frames; the benchmark's own layout (`transition`) covers
// them but holds one gap per window, a twelfth of the short gaps' examples. This schedule keeps
// the short gaps of `random` and adds the long one.

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

struct RandomGapOptions {
  double probability = 0.5;           ///< share of sequences that get the long gap, in [0, 1]
  int64_t min_gap = 5;                ///< shortest long gap n (missing frames)
  int64_t max_gap = 45;               ///< longest n (clipped to N - 2 on shorter sequences)
  std::string weighting = "uniform";  ///< "uniform" or "inverse" (P(n) ∝ 1/n), as `transition`
  /// A window with the gap keeps every other frame as a keypose (dense context and future, as
  /// the LaFAN1 queries), not the random keys.
  bool dense_context = false;
  /// A window with the gap ends at the gap's target keypose a+n+1: the frames after it are
  /// dropped (Schedule::truncates), as in the LaFAN1 queries, which have no future. The other
  /// windows keep every frame (their last one is a keypose).
  bool truncate = false;
};

/// Appends to `errors` what is wrong with the options ("random_gap.probability must be in
/// [0, 1] (got 2)", and the gap range's problems). Shared by the schedule and ScheduleOptions.
void check_random_gap_options(const RandomGapOptions& options, std::vector<std::string>& errors);

/// random_keys(N, ratio); then, with the given probability, a gap length n is drawn and a start
/// a uniformly in [0, N-2-n]: the keys inside (a, a+n+1) are removed and a, a+n+1 are added, so
/// exactly n frames between two keyposes are missing there (with dense_context, only those n);
/// with truncate, the keys after a+n+1 are removed, so the gap's target is the last keypose.
/// Throws DataError when N < 3.
std::vector<int64_t> random_gap_keys(int64_t num_frames, double ratio,
                                     const RandomGapOptions& options, Rng& rng);

class RandomGapSchedule : public Schedule {
 public:
  RandomGapSchedule(double ratio, RandomGapOptions options);
  std::string name() const override { return "random_gap"; }
  std::string describe() const override;
  bool deterministic() const override { return false; }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;
  bool truncates() const override { return options_.truncate; }

 private:
  double ratio_;
  RandomGapOptions options_;
};

}  // namespace aislib::schedules

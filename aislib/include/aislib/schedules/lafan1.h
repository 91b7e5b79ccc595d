#pragma once
// `lafan1`: the LaFAN1 benchmark protocol (Harvey et al. 2020). Frames 0..C-1 are the past
// context (C = 10), all known, so all of them are keyposes; the transition of length n is frames
// [C, C+n); the target keyframe is C+n. Frames after C+n (if the sequence is longer) are known
// future context and are keyposes too.

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

/// {0, ..., C-1} ∪ {C+n, ..., N-1}. gap n < 0 means n = N - C - 1 (the transition fills the
/// sequence). Throws DataError when N < C + n + 1 or n < 1.
std::vector<int64_t> lafan1_keys(int64_t num_frames, int64_t gap = -1, int64_t context = 10);

class Lafan1Schedule : public Schedule {
 public:
  explicit Lafan1Schedule(int64_t gap = -1, int64_t context = 10);
  std::string name() const override { return "lafan1"; }
  std::string describe() const override;
  bool deterministic() const override { return true; }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;

 private:
  int64_t gap_;
  int64_t context_;
};

}  // namespace aislib::schedules

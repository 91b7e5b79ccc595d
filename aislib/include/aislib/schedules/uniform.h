#pragma once
// `uniform`: a keypose every k frames (Δ-Interpolator's training schedule: k = 5).

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

/// 0, k, 2k, ... and N-1 (so the last gap may be shorter than k).
std::vector<int64_t> uniform_keys(int64_t num_frames, int64_t interval);

class UniformSchedule : public Schedule {
 public:
  explicit UniformSchedule(int64_t interval = 5);
  std::string name() const override { return "uniform"; }
  std::string describe() const override;
  bool deterministic() const override { return true; }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;
  int64_t interval() const { return interval_; }

 private:
  int64_t interval_;
};

}  // namespace aislib::schedules

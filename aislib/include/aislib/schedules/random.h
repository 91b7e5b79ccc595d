#pragma once
// `random`: a masked-frame ratio r (r = 0.9 masks 90% of the frames; the paper's Rand. Set).

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

/// K = max(2, round((1 - r) N)) keyposes: 0, N-1 and K-2 interior frames drawn uniformly without
/// replacement, so the masked fraction is 1 - K/N (r up to rounding).
std::vector<int64_t> random_keys(int64_t num_frames, double ratio, Rng& rng);

class RandomSchedule : public Schedule {
 public:
  explicit RandomSchedule(double ratio = 0.9);
  std::string name() const override { return "random"; }
  std::string describe() const override;
  bool deterministic() const override { return false; }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;
  double ratio() const { return ratio_; }

 private:
  double ratio_;
};

}  // namespace aislib::schedules

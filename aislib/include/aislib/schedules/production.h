#pragma once
// `production`: the keyposes stored with the clip (rig::Clip::production_keys): the animator's
// keys of a curve file, or the synthetic generator's true block keys.

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

/// The clip's production keys with 0 and N-1 added. Throws DataError when the clip has none.
std::vector<int64_t> production_keys(const rig::Clip& clip);

class ProductionSchedule : public Schedule {
 public:
  std::string name() const override { return "production"; }
  std::string describe() const override { return "production"; }
  bool deterministic() const override { return true; }
  /// Needs input.clip; throws DataError without it.
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;
};

}  // namespace aislib::schedules

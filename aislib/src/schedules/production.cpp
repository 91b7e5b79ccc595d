#include "aislib/schedules/production.h"

#include "aislib/core/error.h"
#include "aislib/rig/clip.h"

namespace aislib::schedules {

std::vector<int64_t> production_keys(const rig::Clip& clip) {
  if (clip.production_keys.empty()) {
    throw core::DataError("clip '" + clip.name +
                          "' has no production keys (only curve files and generated clips do)");
  }
  const int64_t n = clip.num_frames();
  for (int64_t k : clip.production_keys) {
    if (k < 0 || k >= n) {
      throw core::DataError("clip '" + clip.name + "' has a production key at frame " +
                            std::to_string(k) + " outside 0.." + std::to_string(n - 1));
    }
  }
  return finalize_keys(clip.production_keys, n);
}

std::vector<int64_t> ProductionSchedule::select(const ScheduleInput& input, Rng& /*rng*/) const {
  if (input.clip == nullptr) {
    throw core::DataError("the production schedule needs the clip (its production keys)");
  }
  return production_keys(*input.clip);
}

}  // namespace aislib::schedules

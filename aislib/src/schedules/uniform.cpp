#include "aislib/schedules/uniform.h"

#include <fmt/format.h>

#include "aislib/core/error.h"

namespace aislib::schedules {

std::vector<int64_t> uniform_keys(int64_t num_frames, int64_t interval) {
  if (num_frames < 2)
    throw core::DataError(fmt::format("a schedule needs >= 2 frames, got {}", num_frames));
  if (interval < 1) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("uniform.interval must be >= 1 (got {})", interval));
  }
  std::vector<int64_t> keys;
  for (int64_t k = 0; k < num_frames; k += interval) keys.push_back(k);
  return finalize_keys(std::move(keys), num_frames);
}

UniformSchedule::UniformSchedule(int64_t interval) : interval_(interval) {
  if (interval < 1) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("uniform.interval must be >= 1 (got {})", interval));
  }
}

std::string UniformSchedule::describe() const {
  return fmt::format("uniform(interval={})", interval_);
}

std::vector<int64_t> UniformSchedule::select(const ScheduleInput& input, Rng& /*rng*/) const {
  return uniform_keys(input.num_frames(), interval_);
}

}  // namespace aislib::schedules

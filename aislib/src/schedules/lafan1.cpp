#include "aislib/schedules/lafan1.h"

#include <fmt/format.h>

#include "aislib/core/error.h"

namespace aislib::schedules {

std::vector<int64_t> lafan1_keys(int64_t num_frames, int64_t gap, int64_t context) {
  if (context < 1) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("lafan1.context must be >= 1 (got {})", context));
  }
  const int64_t n = gap < 0 ? num_frames - context - 1 : gap;
  if (n < 1 || num_frames < context + n + 1) {
    throw core::DataError(fmt::format(
        "lafan1 schedule: a transition of {} frames after {} context frames needs at least {} "
        "frames, the sequence has {}",
        n, context, context + std::max<int64_t>(n, 1) + 1, num_frames));
  }
  std::vector<int64_t> keys;
  for (int64_t t = 0; t < context; ++t) keys.push_back(t);               // past context, all known
  for (int64_t t = context + n; t < num_frames; ++t) keys.push_back(t);  // target and future
  return keys;
}

Lafan1Schedule::Lafan1Schedule(int64_t gap, int64_t context) : gap_(gap), context_(context) {
  if (context < 1) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("lafan1.context must be >= 1 (got {})", context));
  }
  if (gap == 0 || gap < -1) {
    throw core::Error(
        core::ErrorClass::kConfig,
        fmt::format("lafan1.gap must be >= 1, or -1 to fill the sequence (got {})", gap));
  }
}

std::string Lafan1Schedule::describe() const {
  return fmt::format("lafan1(gap={}, context={})", gap_, context_);
}

std::vector<int64_t> Lafan1Schedule::select(const ScheduleInput& input, Rng& /*rng*/) const {
  return lafan1_keys(input.num_frames(), gap_, context_);
}

}  // namespace aislib::schedules

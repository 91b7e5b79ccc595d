#include "aislib/schedules/random.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "aislib/core/error.h"

namespace aislib::schedules {

std::vector<int64_t> random_keys(int64_t num_frames, double ratio, Rng& rng) {
  if (num_frames < 2)
    throw core::DataError(fmt::format("a schedule needs >= 2 frames, got {}", num_frames));
  if (!(ratio >= 0 && ratio < 1)) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("random.ratio must be in [0, 1) (got {})", ratio));
  }
  const int64_t count = std::clamp<int64_t>(
      static_cast<int64_t>(std::llround((1.0 - ratio) * static_cast<double>(num_frames))), 2,
      num_frames);
  // Partial Fisher–Yates over the interior frames.
  std::vector<int64_t> interior(num_frames - 2);
  std::iota(interior.begin(), interior.end(), 1);
  const int64_t picks = count - 2;
  for (int64_t i = 0; i < picks; ++i) {
    const int64_t j = uniform_int(rng, i, static_cast<int64_t>(interior.size()) - 1);
    std::swap(interior[i], interior[j]);
  }
  interior.resize(picks);
  return finalize_keys(std::move(interior), num_frames);
}

RandomSchedule::RandomSchedule(double ratio) : ratio_(ratio) {
  if (!(ratio >= 0 && ratio < 1)) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("random.ratio must be in [0, 1) (got {})", ratio));
  }
}

std::string RandomSchedule::describe() const { return fmt::format("random(ratio={})", ratio_); }

std::vector<int64_t> RandomSchedule::select(const ScheduleInput& input, Rng& rng) const {
  return random_keys(input.num_frames(), ratio_, rng);
}

}  // namespace aislib::schedules

#include "aislib/schedules/random_gap.h"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>

#include "aislib/core/error.h"
#include "aislib/schedules/random.h"
#include "aislib/schedules/transition.h"

namespace aislib::schedules {
namespace {

void check(const RandomGapOptions& o) {
  std::vector<std::string> errors;
  check_random_gap_options(o, errors);
  if (!errors.empty()) {
    throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
  }
}

}  // namespace

void check_random_gap_options(const RandomGapOptions& o, std::vector<std::string>& errors) {
  if (!(o.probability >= 0 && o.probability <= 1)) {
    errors.push_back(
        fmt::format("random_gap.probability must be in [0, 1] (got {})", o.probability));
  }
  check_gap_range("random_gap", o.min_gap, o.max_gap, o.weighting, errors);
}

std::vector<int64_t> random_gap_keys(int64_t num_frames, double ratio, const RandomGapOptions& o,
                                     Rng& rng) {
  check(o);
  if (num_frames < 3) {
    throw core::DataError(
        fmt::format("random_gap schedule: a gap between two keyposes needs at least 3 frames, the "
                    "sequence has {}",
                    num_frames));
  }
  // Drawn even when dense_context discards them: the same seed then gives the same gaps with
  // and without it.
  std::vector<int64_t> keys = random_keys(num_frames, ratio, rng);
  if (!bernoulli(rng, o.probability)) return keys;
  const int64_t hi = std::min(o.max_gap, num_frames - 2);
  const int64_t n = sample_gap(std::min(o.min_gap, hi), hi, o.weighting, rng);
  const int64_t a = uniform_int(rng, 0, num_frames - 2 - n);
  const int64_t b = a + n + 1;
  if (o.dense_context) {
    keys.resize(num_frames);
    std::iota(keys.begin(), keys.end(), 0);
  }
  keys.erase(std::remove_if(keys.begin(), keys.end(), [&](int64_t k) { return k > a && k < b; }),
             keys.end());
  keys.push_back(a);
  keys.push_back(b);
  // With truncate the sequence ends at the target b: finalize over its b + 1 frames.
  return finalize_keys(std::move(keys), o.truncate ? b + 1 : num_frames);
}

RandomGapSchedule::RandomGapSchedule(double ratio, RandomGapOptions options)
    : ratio_(ratio), options_(std::move(options)) {
  check(options_);
  if (!(ratio >= 0 && ratio < 1)) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("random_gap: ratio must be in [0, 1) (got {})", ratio));
  }
}

std::string RandomGapSchedule::describe() const {
  return fmt::format(
      "random_gap(ratio={}, probability={}, min_gap={}, max_gap={}, weighting={}, "
      "dense_context={}, truncate={})",
      ratio_, options_.probability, options_.min_gap, options_.max_gap, options_.weighting,
      options_.dense_context, options_.truncate);
}

std::vector<int64_t> RandomGapSchedule::select(const ScheduleInput& input, Rng& rng) const {
  return random_gap_keys(input.num_frames(), ratio_, options_, rng);
}

}  // namespace aislib::schedules

#include "aislib/schedules/transition.h"

#include <fmt/format.h>

#include <algorithm>

#include "aislib/core/error.h"

namespace aislib::schedules {
namespace {

void check(const TransitionOptions& o) {
  std::vector<std::string> errors;
  if (o.context < 1) errors.push_back(fmt::format("transition.context must be >= 1 (got {})", o.context));
  if (o.min_gap < 1) errors.push_back(fmt::format("transition.min_gap must be >= 1 (got {})", o.min_gap));
  if (o.max_gap < o.min_gap) {
    errors.push_back(fmt::format("transition.max_gap ({}) must be >= min_gap ({})", o.max_gap, o.min_gap));
  }
  if (o.weighting != "uniform" && o.weighting != "inverse") {
    errors.push_back(fmt::format("transition.weighting must be uniform or inverse (got '{}')", o.weighting));
  }
  if (!errors.empty()) throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
}

}  // namespace

std::vector<int64_t> transition_keys(int64_t num_frames, const TransitionOptions& o, Rng& rng) {
  check(o);
  if (num_frames < o.context + 2) {
    throw core::DataError(fmt::format(
        "transition schedule: {} context frames, a transition and its target need at least {} frames, the "
        "sequence has {}",
        o.context, o.context + 2, num_frames));
  }
  const int64_t hi = std::min(o.max_gap, num_frames - o.context - 1);
  const int64_t lo = std::min(o.min_gap, hi);
  int64_t n = lo;
  if (o.weighting == "uniform") {
    n = uniform_int(rng, lo, hi);
  } else {
    // P(n) ∝ 1/n by inverting the cumulative sum.
    double total = 0;
    for (int64_t g = lo; g <= hi; ++g) total += 1.0 / static_cast<double>(g);
    double u = uniform01(rng) * total;
    for (n = lo; n < hi; ++n) {
      u -= 1.0 / static_cast<double>(n);
      if (u < 0) break;
    }
  }
  std::vector<int64_t> keys;
  for (int64_t t = 0; t < o.context; ++t) keys.push_back(t);
  keys.push_back(o.context + n);
  return keys;
}

TransitionSchedule::TransitionSchedule(TransitionOptions options) : options_(std::move(options)) {
  check(options_);
}

std::string TransitionSchedule::describe() const {
  return fmt::format("transition(context={}, min_gap={}, max_gap={}, weighting={})", options_.context,
                     options_.min_gap, options_.max_gap, options_.weighting);
}

std::vector<int64_t> TransitionSchedule::select(const ScheduleInput& input, Rng& rng) const {
  return transition_keys(input.num_frames(), options_, rng);
}

}  // namespace aislib::schedules

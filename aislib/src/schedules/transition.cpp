#include "aislib/schedules/transition.h"

#include <fmt/format.h>

#include <algorithm>

#include "aislib/core/error.h"

namespace aislib::schedules {
namespace {

void check(const TransitionOptions& o) {
  std::vector<std::string> errors;
  if (o.context < 1) errors.push_back(fmt::format("transition.context must be >= 1 (got {})", o.context));
  check_gap_range("transition", o.min_gap, o.max_gap, o.weighting, errors);
  if (!errors.empty()) throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
}

}  // namespace

void check_gap_range(const std::string& prefix, int64_t min_gap, int64_t max_gap, const std::string& weighting,
                     std::vector<std::string>& errors) {
  if (min_gap < 1) errors.push_back(fmt::format("{}.min_gap must be >= 1 (got {})", prefix, min_gap));
  if (max_gap < min_gap) {
    errors.push_back(fmt::format("{}.max_gap ({}) must be >= {}.min_gap ({})", prefix, max_gap, prefix, min_gap));
  }
  if (weighting != "uniform" && weighting != "inverse") {
    errors.push_back(fmt::format("{}.weighting must be uniform or inverse (got '{}')", prefix, weighting));
  }
}

int64_t sample_gap(int64_t lo, int64_t hi, const std::string& weighting, Rng& rng) {
  if (weighting == "uniform") return uniform_int(rng, lo, hi);
  // P(n) ∝ 1/n by inverting the cumulative sum.
  double total = 0;
  for (int64_t g = lo; g <= hi; ++g) total += 1.0 / static_cast<double>(g);
  double u = uniform01(rng) * total;
  int64_t n = lo;
  for (; n < hi; ++n) {
    u -= 1.0 / static_cast<double>(n);
    if (u < 0) break;
  }
  return n;
}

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
  const int64_t n = sample_gap(lo, hi, o.weighting, rng);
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

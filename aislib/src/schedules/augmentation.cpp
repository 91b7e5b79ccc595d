#include "aislib/schedules/augmentation.h"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

#include "aislib/core/error.h"

namespace aislib::schedules {

AugmentationParams AugmentationParams::level(int level) {
  // Level 1 is mild (about one changed key in ten), level 3 strong (over half of them); see the
  // table in docs/schedules.md.
  switch (level) {
    case 0:
      return {};
    case 1:
      return {0.05, 0.05, 0.10, 1, 0.10, 1};
    case 2:
      return {0.15, 0.15, 0.25, 2, 0.25, 2};
    case 3:
      return {0.30, 0.30, 0.50, 3, 0.50, 3};
    default:
      throw std::invalid_argument(fmt::format("augmentation level must be 0..3 (got {})", level));
  }
}

void AugmentationParams::validate(std::vector<std::string>& errors) const {
  auto prob = [&](const char* name, double p) {
    if (!(p >= 0 && p <= 1))
      errors.push_back(fmt::format("augmentation.{} must be in [0, 1] (got {})", name, p));
  };
  prob("p_remove", p_remove);
  prob("p_add", p_add);
  prob("p_global_shift", p_global_shift);
  prob("p_jitter", p_jitter);
  if (max_global_shift < 0 || (p_global_shift > 0 && max_global_shift < 1)) {
    errors.push_back(
        fmt::format("augmentation.max_global_shift must be >= 1 when p_global_shift > 0 (got {})",
                    max_global_shift));
  }
  if (max_jitter < 0 || (p_jitter > 0 && max_jitter < 1)) {
    errors.push_back(
        fmt::format("augmentation.max_jitter must be >= 1 when p_jitter > 0 (got {})", max_jitter));
  }
}

std::string AugmentationParams::to_string() const {
  return fmt::format(
      "p_remove={} p_add={} p_global_shift={} max_global_shift={} p_jitter={} max_jitter={}",
      p_remove, p_add, p_global_shift, max_global_shift, p_jitter, max_jitter);
}

namespace {
int64_t signed_offset(Rng& rng, int64_t max_abs) {
  const int64_t magnitude = uniform_int(rng, 1, max_abs);
  return bernoulli(rng, 0.5) ? magnitude : -magnitude;
}
}  // namespace

std::vector<int64_t> augment_keys(const std::vector<int64_t>& keys, int64_t num_frames,
                                  const AugmentationParams& params, Rng& rng) {
  check_keys(keys, num_frames);
  const int64_t last = num_frames - 1;
  // Interior keys only; the ends are put back by finalize_keys.
  std::vector<int64_t> inner;
  for (int64_t k : keys) {
    if (k == 0 || k == last) continue;
    if (!bernoulli(rng, params.p_remove)) inner.push_back(k);
  }
  // Add: one key uniformly inside each gap of >= 2 free frames (gaps of the schedule after
  // removal).
  std::vector<int64_t> bounds;
  bounds.push_back(0);
  bounds.insert(bounds.end(), inner.begin(), inner.end());
  bounds.push_back(last);
  for (size_t i = 1; i < bounds.size(); ++i) {
    const int64_t a = bounds[i - 1];
    const int64_t b = bounds[i];
    if (b - a >= 2 && bernoulli(rng, params.p_add)) inner.push_back(uniform_int(rng, a + 1, b - 1));
  }
  std::sort(inner.begin(), inner.end());
  auto clamp_inner = [&](int64_t k) {
    return std::clamp<int64_t>(k, 1, std::max<int64_t>(1, last - 1));
  };
  if (num_frames > 2 && !inner.empty() && bernoulli(rng, params.p_global_shift)) {
    const int64_t delta = signed_offset(rng, params.max_global_shift);
    for (auto& k : inner) k = clamp_inner(k + delta);
  }
  if (num_frames > 2 && params.p_jitter > 0) {
    for (auto& k : inner) {
      if (bernoulli(rng, params.p_jitter))
        k = clamp_inner(k + signed_offset(rng, params.max_jitter));
    }
  }
  return finalize_keys(std::move(inner), num_frames);
}

int64_t count_changed_keys(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  std::vector<int64_t> diff;
  std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(diff));
  return static_cast<int64_t>(diff.size());
}

AugmentedSchedule::AugmentedSchedule(SchedulePtr base, AugmentationParams params, int level)
    : base_(std::move(base)), params_(params), level_(level) {
  if (!base_) throw std::invalid_argument("AugmentedSchedule needs a base schedule");
  std::vector<std::string> errors;
  params_.validate(errors);
  if (!errors.empty()) {
    throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
  }
}

std::string AugmentedSchedule::describe() const {
  const std::string level = level_ >= 0 ? fmt::format("level {}: ", level_) : std::string();
  return fmt::format("{} + augmentation({}{})", base_->describe(), level, params_.to_string());
}

std::vector<int64_t> AugmentedSchedule::select(const ScheduleInput& input, Rng& rng) const {
  return augment_keys(base_->select(input, rng), input.num_frames(), params_, rng);
}

}  // namespace aislib::schedules

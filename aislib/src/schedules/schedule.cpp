#include "aislib/schedules/schedule.h"

#include <algorithm>

#include "aislib/core/error.h"
#include "aislib/rig/clip.h"

namespace aislib::schedules {

int64_t ScheduleInput::num_frames() const {
  if (features.defined()) return features.size(0);
  if (pose.defined()) return pose.size(0);
  if (clip != nullptr) return clip->num_frames();
  return frames;
}

const torch::Tensor& ScheduleInput::speed_features() const {
  if (features.defined()) return features;
  if (pose.defined()) return pose;
  throw core::DataError("the schedule needs the dense sequence (pose or features), none given");
}

std::vector<int64_t> finalize_keys(std::vector<int64_t> keys, int64_t num_frames) {
  keys.erase(
      std::remove_if(keys.begin(), keys.end(), [&](int64_t k) { return k < 0 || k >= num_frames; }),
      keys.end());
  if (num_frames > 0) {
    keys.push_back(0);
    keys.push_back(num_frames - 1);
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

void check_keys(const std::vector<int64_t>& keys, int64_t num_frames) {
  if (keys.empty() || keys.front() != 0 || keys.back() != num_frames - 1) {
    throw core::DataError("keyposes must start at frame 0 and end at frame N-1 = " +
                          std::to_string(num_frames - 1));
  }
  for (size_t i = 1; i < keys.size(); ++i) {
    if (keys[i] <= keys[i - 1]) {
      throw core::DataError("keyposes must be sorted and unique: " + std::to_string(keys[i - 1]) +
                            " is followed by " + std::to_string(keys[i]));
    }
  }
}

KeyMatch& KeyMatch::operator+=(const KeyMatch& other) {
  predicted += other.predicted;
  reference += other.reference;
  matched += other.matched;
  return *this;
}

KeyMatch match_keys(const std::vector<int64_t>& predicted, const std::vector<int64_t>& reference,
                    int64_t num_frames, int64_t tolerance, bool exclude_endpoints) {
  auto counted = [&](const std::vector<int64_t>& keys) {
    std::vector<int64_t> out;
    for (int64_t k : keys) {
      if (exclude_endpoints && (k == 0 || k == num_frames - 1)) continue;
      out.push_back(k);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  };
  const auto p = counted(predicted);
  const auto r = counted(reference);
  KeyMatch m;
  m.predicted = static_cast<int64_t>(p.size());
  m.reference = static_cast<int64_t>(r.size());
  // Greedy in time order: the earliest unmatched reference within tolerance of each prediction.
  size_t j = 0;
  for (int64_t k : p) {
    while (j < r.size() && r[j] < k - tolerance) ++j;
    if (j < r.size() && r[j] <= k + tolerance) {
      ++m.matched;
      ++j;
    }
  }
  return m;
}

}  // namespace aislib::schedules

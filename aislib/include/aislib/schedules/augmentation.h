#pragma once
// Augmentation of a keypose schedule (paper, "Input Keypose Schedule Augmentation"): random
// removal and addition of keyposes, a global shift of the whole schedule and a local jitter of
// single keyposes. The three levels are tabulated in docs/schedules.md.

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

/// Probabilities and magnitudes of one augmentation. Applied in this order: remove, add, global
/// shift, jitter; the first and last frame are never removed or moved.
struct AugmentationParams {
  double p_remove = 0;           ///< per interior keypose: removed
  double p_add = 0;              ///< per gap of >= 2 frames between keyposes: one key added inside
  double p_global_shift = 0;     ///< per schedule: every interior keypose shifted by the same δ
  int64_t max_global_shift = 0;  ///< |δ| uniform in 1..max
  double p_jitter = 0;           ///< per interior keypose: moved by its own δ
  int64_t max_jitter = 0;        ///< |δ| uniform in 1..max

  /// The paper's levels: 0 (identity), 1 (mild), 2, 3 (strong). Throws std::invalid_argument
  /// outside 0..3.
  static AugmentationParams level(int level);
  void validate(std::vector<std::string>& errors) const;
  std::string to_string() const;
};

/// An augmented copy of keys (sorted, unique, with 0 and N-1; checked). Shifted or jittered keys
/// are clamped to [1, N-2]; keys that land on an existing key merge with it.
std::vector<int64_t> augment_keys(const std::vector<int64_t>& keys, int64_t num_frames,
                                  const AugmentationParams& params, Rng& rng);

/// Number of keys that differ between two schedules: |A \ B| + |B \ A|.
int64_t count_changed_keys(const std::vector<int64_t>& a, const std::vector<int64_t>& b);

/// Any schedule followed by augment_keys (the paper augments DBA).
class AugmentedSchedule : public Schedule {
 public:
  AugmentedSchedule(SchedulePtr base, AugmentationParams params, int level = -1);
  std::string name() const override { return base_->name(); }
  std::string describe() const override;
  bool deterministic() const override { return false; }
  bool truncates() const override { return base_->truncates(); }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;
  const Schedule& base() const { return *base_; }
  const AugmentationParams& params() const { return params_; }

 private:
  SchedulePtr base_;
  AugmentationParams params_;
  int level_;
};

}  // namespace aislib::schedules

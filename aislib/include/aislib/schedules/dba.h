#pragma once
// DBA, the domain-based algorithm input keypose schedule (paper, after Miura et al. 2014,
// "adaptive keypose extraction"): keyposes at local minima of motion speed at several frequency
// scales. The original is not available; docs/schedules.md documents this reconstruction.

#include <torch/types.h>

#include <string>
#include <vector>

#include "aislib/schedules/schedule.h"

namespace aislib::schedules {

/// Every default is documented in docs/schedules.md. Frames are frames of the clip's own rate
/// (the defaults are chosen for 24 fps).
struct DbaOptions {
  /// Finest Gaussian scale σ_0 in frames; scales are σ_k = σ_0 · 2^{k/2}, k = 0..num_scales-1.
  double sigma0 = 0.25;
  int num_scales = 10;
  /// A minimum is kept when its track persists over at least this many consecutive scales.
  int min_scales = 3;
  /// A frame is at rest at scale k when its smoothed rest speed is <= rest_threshold times the
  /// mean smoothed speed of the sequence at that scale. A rest run counts as a minimum at both
  /// ends.
  double rest_threshold = 0.2;
  /// A rest run of at least this many frames is a hold (a minimum at both ends); a shorter one is
  /// a brief stop (one minimum, at its slowest frame).
  int64_t min_hold = 4;
  /// Coarse-to-fine linking radius, in units of the coarser scale's σ (at least 1 frame).
  double track_radius = 2.0;
  /// Minimum distance in frames between two keyposes (also to the first and last frame).
  int64_t min_gap = 2;
  /// Optional per-dimension weights of the velocity norm ([F] values); empty means all ones.
  std::vector<double> weights;

  /// Appends one message per invalid field.
  void validate(std::vector<std::string>& errors) const;
  std::string to_string() const;
};

/// Per-frame speeds of a sequence x [N, F] (any float dtype), as float64 [2, N]:
/// row 0, the motion speed s_t = (e_{t-1} + e_t) / 2 with e_t = ||w ⊙ (x_{t+1} - x_t)||_2
/// (one-sided at the ends); row 1, the rest speed r_t = min(e_{t-1}, e_t), zero on every frame of
/// a held pose including both of its ends. N >= 2.
torch::Tensor dba_speeds(const torch::Tensor& x, const std::vector<double>& weights = {});

/// Both speed rows smoothed at every scale: [2, K, N] float64 (Gaussian conv1d over all scales
/// at once, edges replicated, kernels truncated at 4σ and normalised).
torch::Tensor dba_smooth(const torch::Tensor& speeds, const DbaOptions& options);

/// One track of a minimum through the scales.
struct DbaTrack {
  int64_t frame = 0;   ///< position at the finest scale the track reaches
  int finest = 0;      ///< that scale's index k
  int num_scales = 0;  ///< number of consecutive scales the track persists over
  bool rest = false;   ///< at the finest scale it is the end of a rest run (a hold boundary)
};

/// The intermediate results, for diagnostics and tests.
struct DbaTrace {
  torch::Tensor smoothed;                    ///< [2, K, N] as dba_smooth
  std::vector<std::vector<int64_t>> minima;  ///< per scale k, sorted frames
  std::vector<DbaTrack> tracks;              ///< all tracks, before filtering
};

/// The DBA keyposes of x [N, F]: sorted, unique, always with 0 and N-1.
std::vector<int64_t> dba_keyposes(const torch::Tensor& x, const DbaOptions& options = {},
                                  DbaTrace* trace = nullptr);

class DbaSchedule : public Schedule {
 public:
  explicit DbaSchedule(DbaOptions options = {});
  std::string name() const override { return "dba"; }
  std::string describe() const override;
  bool deterministic() const override { return true; }
  std::vector<int64_t> select(const ScheduleInput& input, Rng& rng) const override;
  const DbaOptions& options() const { return options_; }

 private:
  DbaOptions options_;
};

}  // namespace aislib::schedules

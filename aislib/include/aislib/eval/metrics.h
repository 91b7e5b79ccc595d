#pragma once
// Evaluation metrics: the paper's Shift-Tolerant L1 (STL1), NPSS (Gopalakrishnan et al. 2018) as
// in the LaFAN1 benchmark, and the benchmark's L2P / L2Q. See docs/metrics.md.

#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace aislib::eval {

/// STL1 of every sequence of a padded batch (paper, "Metrics"):
///   STL1 = 1/N Σ_{i=0}^{K-2} min_{δ∈[-L_i, L_i]} Σ_{j=0}^{L_i-1} ||gt[k_i+j] - pred[k_i+δ+j]||_1
/// with L_i = k_{i+1} - k_i and N the sequence's length. Shifts that would read the prediction
/// outside [0, N-1] are not considered (δ = 0 always is). Computed in whatever space the poses are
/// given in: pass normalised poses (the paper's convention).
///
/// pred, gt [B, N, D]; keymask [B, N] bool; lengths [B] int64 (undefined: every sequence has N
/// frames). Frames 0 and lengths[b]-1 are always keyposes, as in rig::make_masked_batch; keymask
/// entries on padding are ignored and padding rows may hold anything (also NaN).
/// Returns [B] in the promoted floating dtype of pred and gt.
///
/// Vectorised over the batch, the frames and the shifts; the shifts are processed in chunks so
/// that no intermediate exceeds `max_elements` elements (B × shifts × N × D).
torch::Tensor stl1(const torch::Tensor& pred, const torch::Tensor& gt, const torch::Tensor& keymask,
                   const torch::Tensor& lengths = {}, int64_t max_elements = int64_t{1} << 23);

/// STL1 and each pose dimension's part of it, to see which dimensions an STL1 comes from.
struct Stl1Parts {
  torch::Tensor stl1;  ///< [B], as stl1() gives it on CPU
  /// [B, D]: 1/N Σ_i Σ_j |gt[k_i+j] - pred[k_i+δ_i+j]|_d at the shift δ_i that STL1 chose for
  /// subsequence i (the first minimising one), so Σ_d by_dimension[b, d] = stl1[b] up to rounding.
  torch::Tensor by_dimension;
};

/// STL1 with its split over the dimensions; arguments as stl1(). Computed on CPU, in float32 when
/// both inputs are float32, else float64.
Stl1Parts stl1_parts(const torch::Tensor& pred, const torch::Tensor& gt,
                     const torch::Tensor& keymask, const torch::Tensor& lengths = {});

/// STL1 with the keyposes of every sequence given as sorted index lists (keys[b] ⊂ [0, N_b-1]).
torch::Tensor stl1(const torch::Tensor& pred, const torch::Tensor& gt,
                   const std::vector<std::vector<int64_t>>& keys,
                   const torch::Tensor& lengths = {});

/// Plain L1 of every sequence: 1/N Σ_t ||gt[t] - pred[t]||_1 (STL1's δ = 0 term, with the last
/// keypose included). [B].
torch::Tensor l1(const torch::Tensor& pred, const torch::Tensor& gt,
                 const torch::Tensor& lengths = {});

/// The two [B, D] pieces NPSS averages: the EMD between the cumulative normalised power spectra
/// of every (sequence, dimension) and its weight, the ground truth's total power. Keeping them
/// lets a caller aggregate NPSS over several batches exactly as over one.
struct NpssParts {
  torch::Tensor emd;     ///< [B, D]
  torch::Tensor weight;  ///< [B, D]
};

/// NPSS pieces, exactly the LaFAN1 benchmark's computation on [B, T, D] inputs: an FFT over T,
/// power = (real part)², each (sequence, dimension) power normalised by its sum over T and
/// cumulated over T; EMD = L1 norm over T of the difference of the two cumulative spectra.
/// With lengths (padded batches, the rig-sequence variant) every sequence is transformed over its
/// own lengths[b] frames. A ground-truth dimension with zero total power has weight 0 (the
/// benchmark would divide by zero); a zero-power prediction has an all-zero normalised spectrum.
NpssParts npss_parts(const torch::Tensor& pred, const torch::Tensor& gt,
                     const torch::Tensor& lengths = {});

/// NPSS = Σ emd·weight / Σ weight over all (sequence, dimension): a 0-dim tensor.
torch::Tensor npss(const torch::Tensor& pred, const torch::Tensor& gt,
                   const torch::Tensor& lengths = {});

/// Running NPSS over batches.
class NpssAccumulator {
 public:
  void add(const NpssParts& parts);
  /// The weighted mean so far; NaN when nothing with non-zero weight was added.
  double value() const;

 private:
  double weighted_emd_ = 0;
  double weight_ = 0;
};

/// L2P of the LaFAN1 benchmark: positions [..., J, 3] (global, from FK), normalised per
/// coordinate by the training windows' statistics (mean and std [J*3], joint-major j*3+c), the L2
/// norm over the J*3 values, then the mean over everything else (windows, frames). The mean cancels
/// in the difference but is applied as the benchmark does. 0-dim tensor.
torch::Tensor l2p(const torch::Tensor& pred_positions, const torch::Tensor& gt_positions,
                  const torch::Tensor& mean, const torch::Tensor& std);

/// L2Q of the LaFAN1 benchmark: global quaternions [..., J, 4], L2 norm over the J*4 values,
/// mean over everything else. No normalisation and no sign fix. 0-dim tensor.
torch::Tensor l2q(const torch::Tensor& pred_quats, const torch::Tensor& gt_quats);

}  // namespace aislib::eval

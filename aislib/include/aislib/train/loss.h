#pragma once
// The paper's reconstruction loss: a multidimensional L1 with one learnable uncertainty weight per
// pose dimension (Liebel & Koerner 2018):
//   L_t = sum_d ( |p_pred - p_gt|_{t,d} / (2 sigma_d^2) + log(1 + sigma_d^2) ),
// averaged over the counted frames of the batch. Plain L1 (sum_d |p_pred - p_gt|_{t,d}, same
// averaging) is available for comparison.

#include <torch/arg.h>
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>

#include <string>
#include <vector>

namespace aislib::train {

/// Which frames the loss averages over. Padding frames never count.
enum class LossFrames {
  kAll,          ///< every real frame, keyposes included (default; the paper's per-frame loss)
  kNonKeyposes,  ///< only the frames to in-between
};

/// How the counted frames of a batch are averaged.
enum class LossReduction {
  kFrames,     ///< one mean over every counted frame of the batch (default): long sequences weigh more
  kSequences,  ///< each sequence's mean over its counted frames, then the mean over the sequences
               ///< that have any: every sequence (e.g. every transition length) weighs the same
  /// each sequence's mean weighted by 1 / n_b (its counted frames), the weights normalised to sum
  /// to 1: interpolation's error grows about linearly with a transition's length, so a short
  /// transition's improvement weighs as much, relative to interpolation, as a long one's
  kInverseLength,
};

enum class LossWeighting {
  kUncertainty,  ///< learnable sigma_d (default, paper)
  kNone,         ///< plain L1
};

struct PoseLossOptions {
  explicit PoseLossOptions(int64_t pose_dim) : pose_dim_(pose_dim) {}
  /// D.
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(LossWeighting, weighting) = LossWeighting::kUncertainty;
  TORCH_ARG(LossFrames, frames) = LossFrames::kAll;
  TORCH_ARG(LossReduction, reduction) = LossReduction::kFrames;
};

/// The options from their config names (train.loss, train.loss_frames, train.loss_reduction):
/// weighting uncertainty | l1 (or none), frames all | non_keyposes, reduction frames | sequences |
/// inverse_length.
/// An unknown name throws std::invalid_argument naming the choices.
PoseLossOptions pose_loss_options(int64_t pose_dim, const std::string& weighting,
                                  const std::string& frames, const std::string& reduction);

/// The frames that count: valid, and not a keypose when frames = kNonKeyposes. [B, N] bool.
torch::Tensor loss_frame_mask(const torch::Tensor& valid, const torch::Tensor& keymask,
                              LossFrames frames);

/// The weight of each frame in the batch's loss, [B, N] float32: kFrames, mask / C (C counted
/// frames); kSequences, mask / (n_b S) (n_b counted frames of sequence b, S sequences with
/// n_b > 0); kInverseLength, mask / (n_b^2 sum_b' 1/n_b'). The weights sum to 1, or are all 0
/// when no frame counts.
torch::Tensor frame_weights(const torch::Tensor& frame_mask, LossReduction reduction);

/// The loss of per_frame [B, N] (a value per frame) over the frames of frame_mask, weighted by
/// frame_weights: the one reduction of the pose loss and the FK position loss.
torch::Tensor reduce_frames(const torch::Tensor& per_frame, const torch::Tensor& frame_mask,
                            LossReduction reduction);

/// What the loss averages over, as the units' weights (for data-parallel scaling,
/// distributed_loss): the frames ([B, N] bool, kFrames), the sequences with a counted frame
/// ([B, 1] bool, kSequences) or their weights 1 / n_b ([B, 1] float, kInverseLength).
torch::Tensor loss_units(const torch::Tensor& frame_mask, LossReduction reduction);

/// sum_d (|pred - gt| / (2 sigma^2) + log(1 + sigma^2)) averaged over the frames where
/// frame_mask [B, N] is true (0 when none is), as `reduction` says. pred, gt [B, N, D], sigma [D].
torch::Tensor uncertainty_l1(const torch::Tensor& pred, const torch::Tensor& gt,
                             const torch::Tensor& sigma, const torch::Tensor& frame_mask,
                             LossReduction reduction = LossReduction::kFrames);

/// sum_d |pred - gt| averaged over the frames where frame_mask is true (0 when none is).
torch::Tensor frame_l1(const torch::Tensor& pred, const torch::Tensor& gt,
                       const torch::Tensor& frame_mask,
                       LossReduction reduction = LossReduction::kFrames);

class PoseLossImpl : public torch::nn::Module {
 public:
  explicit PoseLossImpl(const PoseLossOptions& options);
  /// pred, gt [B, N, D]; valid, keymask [B, N] bool. Returns the scalar loss.
  torch::Tensor forward(const torch::Tensor& pred, const torch::Tensor& gt,
                        const torch::Tensor& valid, const torch::Tensor& keymask);
  /// The sigma_d parameters (empty for plain L1): give them to the optimizer without weight
  /// decay, which would pull sigma towards 0 and blow up 1 / (2 sigma^2).
  std::vector<torch::Tensor> sigma_parameters() const;
  void pretty_print(std::ostream& stream) const override;

  PoseLossOptions options;
  torch::Tensor sigma;  ///< [D], initialised to 1; undefined for plain L1
};
TORCH_MODULE(PoseLoss);

}  // namespace aislib::train

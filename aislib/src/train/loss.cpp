#include "aislib/train/loss.h"

#include <stdexcept>
#include <string>

namespace aislib::train {
namespace {

void check_inputs(const torch::Tensor& pred, const torch::Tensor& gt,
                  const torch::Tensor& frame_mask) {
  if (pred.dim() != 3 || pred.sizes() != gt.sizes()) {
    throw std::invalid_argument("loss: pred and gt must be the same [B, N, D], got " +
                                c10::str(pred.sizes()) + " and " + c10::str(gt.sizes()));
  }
  if (frame_mask.dim() != 2 || frame_mask.size(0) != pred.size(0) ||
      frame_mask.size(1) != pred.size(1)) {
    throw std::invalid_argument("loss: frame mask must be [B, N] = [" +
                                std::to_string(pred.size(0)) + ", " + std::to_string(pred.size(1)) +
                                "], got " + c10::str(frame_mask.sizes()));
  }
}

// |pred - gt|, 0 outside the counted frames. Masking before any arithmetic keeps NaN on padding
// out of the gradients too (0 * NaN would poison sigma's gradient).
torch::Tensor masked_abs_error(const torch::Tensor& pred, const torch::Tensor& gt,
                               const torch::Tensor& frame_mask) {
  auto diff = pred - gt;
  return torch::where(frame_mask.unsqueeze(-1), diff, torch::zeros_like(diff)).abs();
}

// Mean of per_frame [B, N] over the counted frames (0 when there are none).
torch::Tensor masked_mean(const torch::Tensor& per_frame, const torch::Tensor& frame_mask) {
  auto total = torch::where(frame_mask, per_frame, torch::zeros_like(per_frame)).sum();
  return total / frame_mask.sum().clamp_min(1).to(per_frame.scalar_type());
}

}  // namespace

torch::Tensor loss_frame_mask(const torch::Tensor& valid, const torch::Tensor& keymask,
                              LossFrames frames) {
  auto mask = valid.to(torch::kBool);
  if (frames == LossFrames::kNonKeyposes) mask = mask & ~keymask.to(torch::kBool);
  return mask;
}

torch::Tensor uncertainty_l1(const torch::Tensor& pred, const torch::Tensor& gt,
                             const torch::Tensor& sigma, const torch::Tensor& frame_mask) {
  check_inputs(pred, gt, frame_mask);
  if (sigma.dim() != 1 || sigma.size(0) != pred.size(2)) {
    throw std::invalid_argument("loss: sigma must be [D] = [" + std::to_string(pred.size(2)) +
                                "], got " + c10::str(sigma.sizes()));
  }
  const auto mask = frame_mask.to(torch::kBool);
  auto s2 = sigma * sigma;
  auto per_frame = (masked_abs_error(pred, gt, mask) / (2 * s2) + torch::log1p(s2)).sum(-1);
  return masked_mean(per_frame, mask);
}

torch::Tensor frame_l1(const torch::Tensor& pred, const torch::Tensor& gt,
                       const torch::Tensor& frame_mask) {
  check_inputs(pred, gt, frame_mask);
  const auto mask = frame_mask.to(torch::kBool);
  return masked_mean(masked_abs_error(pred, gt, mask).sum(-1), mask);
}

PoseLossImpl::PoseLossImpl(const PoseLossOptions& options_) : options(options_) {
  if (options.pose_dim() < 1) throw std::invalid_argument("PoseLoss: pose_dim must be >= 1");
  if (options.weighting() == LossWeighting::kUncertainty) {
    sigma = register_parameter("sigma", torch::ones({options.pose_dim()}));
  }
}

torch::Tensor PoseLossImpl::forward(const torch::Tensor& pred, const torch::Tensor& gt,
                                    const torch::Tensor& valid, const torch::Tensor& keymask) {
  const auto mask = loss_frame_mask(valid, keymask, options.frames());
  if (options.weighting() == LossWeighting::kUncertainty) {
    return uncertainty_l1(pred, gt, sigma, mask);
  }
  return frame_l1(pred, gt, mask);
}

std::vector<torch::Tensor> PoseLossImpl::sigma_parameters() const {
  if (!sigma.defined()) return {};
  return {sigma};
}

void PoseLossImpl::pretty_print(std::ostream& stream) const {
  stream << "PoseLoss(D=" << options.pose_dim() << ", weighting="
         << (options.weighting() == LossWeighting::kUncertainty ? "uncertainty" : "none")
         << ", frames=" << (options.frames() == LossFrames::kAll ? "all" : "non_keyposes") << ")";
}

}  // namespace aislib::train

#include "aislib/train/loss.h"

#include <ATen/Parallel.h>
#include <torch/autograd.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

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

// The uncertainty-weighted L1 as one autograd node with one pass over [B, N, D] each way (through
// torch it is about 8 kernels forward and 10 backward). With S_d = sum over counted frames of
// |pred - gt|_d and C counted frames: loss = (sum_d S_d / (2 sigma_d^2) + C sum_d
// log(1 + sigma_d^2)) / max(C, 1); d pred = mask sign(pred - gt) / (2 sigma_d^2 max(C, 1)),
// d sigma_d = (-S_d / sigma_d^3 + 2 C sigma_d / (1 + sigma_d^2)) / max(C, 1).
class UncertaintyL1 : public torch::autograd::Function<UncertaintyL1> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, torch::Tensor pred,
                               torch::Tensor gt, torch::Tensor sigma, torch::Tensor mask) {
    pred = pred.contiguous();
    gt = gt.contiguous();
    mask = mask.contiguous();
    const int64_t frames = pred.size(0) * pred.size(1), d = pred.size(2);
    const float *p = pred.data_ptr<float>(), *g = gt.data_ptr<float>();
    const bool* m = mask.data_ptr<bool>();
    // Per-thread partial sums (double: a window holds millions of terms).
    std::vector<std::vector<double>> partial(static_cast<size_t>(at::get_num_threads()),
                                             std::vector<double>(static_cast<size_t>(d), 0.0));
    at::parallel_for(0, frames, 64, [&](int64_t begin, int64_t end) {
      auto& sum = partial[static_cast<size_t>(at::get_thread_num())];
      for (int64_t f = begin; f < end; ++f) {
        if (!m[f]) continue;
        const float *pf = p + f * d, *gf = g + f * d;
        for (int64_t j = 0; j < d; ++j) sum[j] += std::fabs(pf[j] - gf[j]);
      }
    });
    int64_t count = 0;
    for (int64_t f = 0; f < frames; ++f) count += m[f] ? 1 : 0;
    auto abs_sum = torch::zeros({d}, torch::kDouble);
    double* s = abs_sum.data_ptr<double>();
    for (const auto& part : partial) {
      for (int64_t j = 0; j < d; ++j) s[j] += part[j];
    }
    const auto sig = sigma.to(torch::kDouble).contiguous();
    const double* sd = sig.data_ptr<double>();
    double total = 0;
    if (count > 0) {
      for (int64_t j = 0; j < d; ++j) {
        const double s2 = sd[j] * sd[j];
        total += s[j] / (2 * s2) + static_cast<double>(count) * std::log1p(s2);
      }
      total /= static_cast<double>(count);
    }
    ctx->save_for_backward({pred, gt, sigma, mask, abs_sum});
    ctx->saved_data["count"] = count;
    return torch::full({}, total, pred.options());
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &pred = saved[0], &gt = saved[1], &sigma = saved[2], &mask = saved[3];
    const auto& abs_sum = saved[4];
    const int64_t count = ctx->saved_data["count"].toInt();
    const double norm = grads[0].item<double>() / static_cast<double>(std::max<int64_t>(count, 1));
    const int64_t frames = pred.size(0) * pred.size(1), d = pred.size(2);
    const auto sig = sigma.to(torch::kDouble).contiguous();
    const double* sd = sig.data_ptr<double>();
    torch::Tensor d_pred;
    if (ctx->needs_input_grad(0)) {
      d_pred = torch::empty_like(pred);
      std::vector<float> scale(static_cast<size_t>(d));
      for (int64_t j = 0; j < d; ++j) scale[j] = static_cast<float>(norm / (2 * sd[j] * sd[j]));
      const float *p = pred.data_ptr<float>(), *g = gt.data_ptr<float>();
      const bool* m = mask.data_ptr<bool>();
      float* out = d_pred.data_ptr<float>();
      at::parallel_for(0, frames, 64, [&](int64_t begin, int64_t end) {
        for (int64_t f = begin; f < end; ++f) {
          float* of = out + f * d;
          if (!m[f]) {
            std::fill(of, of + d, 0.0f);
            continue;
          }
          const float *pf = p + f * d, *gf = g + f * d;
          for (int64_t j = 0; j < d; ++j) {
            const float e = pf[j] - gf[j];
            of[j] = e > 0 ? scale[j] : (e < 0 ? -scale[j] : 0.0f);
          }
        }
      });
    }
    torch::Tensor d_sigma;
    if (ctx->needs_input_grad(2)) {
      auto ds = torch::zeros({d}, torch::kDouble);
      if (count > 0) {
        const double* s = abs_sum.data_ptr<double>();
        double* out = ds.data_ptr<double>();
        for (int64_t j = 0; j < d; ++j) {
          const double sj = sd[j];
          out[j] = norm * (-s[j] / (sj * sj * sj) +
                           2.0 * static_cast<double>(count) * sj / (1.0 + sj * sj));
        }
      }
      d_sigma = ds.to(sigma.scalar_type());
    }
    return {d_pred, torch::Tensor(), d_sigma, torch::Tensor()};
  }
};

bool fusable_loss(const torch::Tensor& pred, const torch::Tensor& gt, const torch::Tensor& sigma) {
  return pred.device().is_cpu() && pred.scalar_type() == at::kFloat &&
         gt.scalar_type() == at::kFloat && gt.device().is_cpu() && sigma.device().is_cpu() &&
         sigma.scalar_type() == at::kFloat;
}

}  // namespace

torch::Tensor loss_frame_mask(const torch::Tensor& valid, const torch::Tensor& keymask,
                              LossFrames frames) {
  auto mask = valid.to(torch::kBool);
  if (frames == LossFrames::kNonKeyposes) mask = mask & ~keymask.to(torch::kBool);
  return mask;
}

PoseLossOptions pose_loss_options(int64_t pose_dim, const std::string& weighting,
                                  const std::string& frames, const std::string& reduction) {
  auto unknown = [](const std::string& what, const std::string& got, const std::string& choices) {
    return std::invalid_argument("loss " + what + ": expected " + choices + ", got '" + got + "'");
  };
  PoseLossOptions o(pose_dim);
  if (weighting == "uncertainty") {
    o.weighting(LossWeighting::kUncertainty);
  } else if (weighting == "l1" || weighting == "none") {
    o.weighting(LossWeighting::kNone);
  } else {
    throw unknown("weighting", weighting, "'uncertainty' or 'l1' ('none')");
  }
  if (frames == "all" || frames == "non_keyposes") {
    o.frames(frames == "all" ? LossFrames::kAll : LossFrames::kNonKeyposes);
  } else {
    throw unknown("frames", frames, "'all' or 'non_keyposes'");
  }
  if (reduction == "frames") {
    o.reduction(LossReduction::kFrames);
  } else if (reduction == "sequences") {
    o.reduction(LossReduction::kSequences);
  } else if (reduction == "inverse_length") {
    o.reduction(LossReduction::kInverseLength);
  } else {
    throw unknown("reduction", reduction, "'frames', 'sequences' or 'inverse_length'");
  }
  return o;
}

torch::Tensor frame_weights(const torch::Tensor& frame_mask, LossReduction reduction) {
  const auto m = frame_mask.to(torch::kBool).to(torch::kFloat);
  if (reduction == LossReduction::kFrames) return m / m.sum().clamp_min(1);
  const auto per_sequence = m.sum(1, /*keepdim=*/true).clamp_min(1);  // n_b
  const auto units = loss_units(frame_mask, reduction).to(torch::kFloat);
  // kSequences: 1 / (n_b S); kInverseLength: (1 / n_b) / sum_b' (1 / n_b'), spread over n_b frames.
  return m * units / (per_sequence * units.sum().clamp_min(1e-12));
}

torch::Tensor loss_units(const torch::Tensor& frame_mask, LossReduction reduction) {
  const auto m = frame_mask.to(torch::kBool);
  if (reduction == LossReduction::kFrames) return m;
  const auto any = m.any(1, /*keepdim=*/true);
  if (reduction == LossReduction::kSequences) return any;
  return any.to(torch::kFloat) / m.sum(1, /*keepdim=*/true).clamp_min(1).to(torch::kFloat);
}

torch::Tensor uncertainty_l1(const torch::Tensor& pred, const torch::Tensor& gt,
                             const torch::Tensor& sigma, const torch::Tensor& frame_mask,
                             LossReduction reduction) {
  check_inputs(pred, gt, frame_mask);
  if (sigma.dim() != 1 || sigma.size(0) != pred.size(2)) {
    throw std::invalid_argument("loss: sigma must be [D] = [" + std::to_string(pred.size(2)) +
                                "], got " + c10::str(sigma.sizes()));
  }
  const auto mask = frame_mask.to(torch::kBool);
  // The fused node averages over frames; a per-sequence mean takes the torch path.
  if (reduction == LossReduction::kFrames && fusable_loss(pred, gt, sigma)) {
    return UncertaintyL1::apply(pred, gt, sigma, mask);
  }
  auto s2 = sigma * sigma;
  auto per_frame = (masked_abs_error(pred, gt, mask) / (2 * s2) + torch::log1p(s2)).sum(-1);
  return reduce_frames(per_frame, mask, reduction);
}

torch::Tensor frame_l1(const torch::Tensor& pred, const torch::Tensor& gt,
                       const torch::Tensor& frame_mask, LossReduction reduction) {
  check_inputs(pred, gt, frame_mask);
  const auto mask = frame_mask.to(torch::kBool);
  return reduce_frames(masked_abs_error(pred, gt, mask).sum(-1), mask, reduction);
}

torch::Tensor reduce_frames(const torch::Tensor& per_frame, const torch::Tensor& frame_mask,
                            LossReduction reduction) {
  const auto mask = frame_mask.to(torch::kBool);
  if (reduction == LossReduction::kFrames) return masked_mean(per_frame, mask);
  // where, not a product: a NaN on an uncounted frame must not reach the sum.
  const auto kept = torch::where(mask, per_frame, torch::zeros_like(per_frame));
  return (kept * frame_weights(mask, reduction).to(per_frame.scalar_type())).sum();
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
    return uncertainty_l1(pred, gt, sigma, mask, options.reduction());
  }
  return frame_l1(pred, gt, mask, options.reduction());
}

std::vector<torch::Tensor> PoseLossImpl::sigma_parameters() const {
  if (!sigma.defined()) return {};
  return {sigma};
}

void PoseLossImpl::pretty_print(std::ostream& stream) const {
  stream << "PoseLoss(D=" << options.pose_dim() << ", weighting="
         << (options.weighting() == LossWeighting::kUncertainty ? "uncertainty" : "none")
         << ", frames=" << (options.frames() == LossFrames::kAll ? "all" : "non_keyposes")
         << (options.reduction() == LossReduction::kSequences        ? ", reduction=sequences"
             : options.reduction() == LossReduction::kInverseLength ? ", reduction=inverse_length"
                                                                     : "")
         << ")";
}

}  // namespace aislib::train

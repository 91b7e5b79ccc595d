#include "aislib/models/condmdi.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/dropout.h>
#include <torch/nn/functional/padding.h>
#include <torch/nn/functional/pooling.h>
#include <torch/nn/functional/upsampling.h>

#include <cmath>
#include <stdexcept>

namespace aislib::models {
namespace F = torch::nn::functional;

torch::Tensor cosine_alpha_bar(int64_t steps) {
  const double s = 0.008;
  auto f = [&](double u) {
    const double c = std::cos((u / static_cast<double>(steps) + s) / (1 + s) * M_PI / 2);
    return c * c;
  };
  auto abar = torch::empty({steps}, torch::kFloat64);
  double running = 1.0;
  for (int64_t t = 0; t < steps; ++t) {
    const double beta = std::min(1.0 - f(t + 1) / f(t), 0.999);
    running *= 1.0 - beta;
    abar[t] = running;
  }
  return abar;
}

std::vector<int64_t> respaced_timesteps(int64_t diffusion_steps, int64_t sample_steps) {
  if (sample_steps < 1 || sample_steps > diffusion_steps) {
    throw std::invalid_argument("respaced_timesteps: need 1 <= sample_steps <= diffusion_steps");
  }
  if (sample_steps == 1) return {diffusion_steps - 1};
  std::vector<int64_t> out;
  for (int64_t i = 0; i < sample_steps; ++i) {
    out.push_back(static_cast<int64_t>(
        std::llround(static_cast<double>(i) * static_cast<double>(diffusion_steps - 1) /
                     static_cast<double>(sample_steps - 1))));
  }
  return out;
}

MaskedGroupNormImpl::MaskedGroupNormImpl(int64_t groups_, int64_t channels_)
    : groups(groups_), channels(channels_) {
  if (channels % groups != 0) {
    throw std::invalid_argument("MaskedGroupNorm: " + std::to_string(groups) +
                                " groups do not divide " + std::to_string(channels) + " channels");
  }
  weight = register_parameter("weight", torch::ones({channels}));
  bias = register_parameter("bias", torch::zeros({channels}));
}

torch::Tensor MaskedGroupNormImpl::forward(const torch::Tensor& x, const torch::Tensor& mask) {
  const int64_t b = x.size(0), n = x.size(2);
  auto xg = x.view({b, groups, channels / groups, n});
  auto m = mask.view({b, 1, 1, n});
  auto count = (m.sum({2, 3}, true) * static_cast<double>(channels / groups)).clamp_min(1.0);
  auto mean = (xg * m).sum({2, 3}, true) / count;
  auto var = ((xg - mean) * m).pow(2).sum({2, 3}, true) / count;
  auto y = ((xg - mean) * torch::rsqrt(var + 1e-5)).view({b, channels, n});
  return (y * weight.view({1, channels, 1}) + bias.view({1, channels, 1})) * mask;
}

UnetBlockImpl::UnetBlockImpl(int64_t in_channels, int64_t out_channels, int64_t time_dim,
                             int64_t groups, double dropout)
    : dropout_(dropout) {
  norm1 = register_module("norm1", MaskedGroupNorm(groups, in_channels));
  conv1 = register_module(
      "conv1",
      torch::nn::Conv1d(torch::nn::Conv1dOptions(in_channels, out_channels, 3).padding(1)));
  film = register_module("film", torch::nn::Linear(time_dim, 2 * out_channels));
  norm2 = register_module("norm2", MaskedGroupNorm(groups, out_channels));
  conv2 = register_module(
      "conv2",
      torch::nn::Conv1d(torch::nn::Conv1dOptions(out_channels, out_channels, 3).padding(1)));
  if (in_channels != out_channels) {
    skip = register_module("skip", torch::nn::Conv1d(in_channels, out_channels, 1));
  }
}

torch::Tensor UnetBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& time,
                                     const torch::Tensor& mask) {
  auto h = conv1->forward(F::silu(norm1->forward(x, mask))) * mask;
  auto ss = film->forward(F::silu(time)).unsqueeze(2).chunk(2, 1);  // scale, shift [B, C, 1]
  h = (norm2->forward(h, mask) * (1 + ss[0]) + ss[1]) * mask;  // the shift must not reach padding
  h = F::dropout(F::silu(h), F::DropoutFuncOptions().p(dropout_).training(is_training()));
  h = conv2->forward(h);
  return ((skip ? skip->forward(x) : x) + h) * mask;
}

CondMdiHeadImpl::CondMdiHeadImpl(const HeadOptions& options_) : options(options_) {
  options.layout().validate();
  const auto& c = options.diffusion();
  if (c.multipliers.empty()) throw std::invalid_argument("CondMdiHead: no U-Net levels");
  if (c.sample_steps < 1 || c.sample_steps > c.diffusion_steps) {
    throw std::invalid_argument("CondMdiHead: need 1 <= sample_steps <= diffusion_steps");
  }
  alpha_bar_ = cosine_alpha_bar(c.diffusion_steps);
  const int64_t d = options.layout().pose_dim, w = c.width, time_dim = 4 * w;
  time1_ = register_module("time1", torch::nn::Linear(w, time_dim));
  time2_ = register_module("time2", torch::nn::Linear(time_dim, time_dim));
  input_ = register_module(
      "input",
      torch::nn::Conv1d(torch::nn::Conv1dOptions(d + options.hidden_dim(), w, 3).padding(1)));
  down_ = register_module("down", torch::nn::ModuleList());
  downsample_ = register_module("downsample", torch::nn::ModuleList());
  up_ = register_module("up", torch::nn::ModuleList());
  upsample_ = register_module("upsample", torch::nn::ModuleList());
  const int64_t levels = static_cast<int64_t>(c.multipliers.size());
  std::vector<int64_t> channels;
  int64_t previous = w;
  for (int64_t i = 0; i < levels; ++i) {
    const int64_t ch = w * c.multipliers[i];
    channels.push_back(ch);
    down_->push_back(UnetBlock(previous, ch, time_dim, c.groups, c.dropout));
    if (i + 1 < levels) {
      downsample_->push_back(
          torch::nn::Conv1d(torch::nn::Conv1dOptions(ch, ch, 3).stride(2).padding(1)));
    }
    previous = ch;
  }
  middle_ = register_module("middle", UnetBlock(previous, previous, time_dim, c.groups, c.dropout));
  for (int64_t i = levels - 1; i >= 0; --i) {
    up_->push_back(UnetBlock(previous + channels[i], channels[i], time_dim, c.groups, c.dropout));
    if (i > 0) {
      upsample_->push_back(
          torch::nn::Conv1d(torch::nn::Conv1dOptions(channels[i], channels[i], 3).padding(1)));
    }
    previous = channels[i];
  }
  output_norm_ = register_module("output_norm", MaskedGroupNorm(c.groups, channels[0]));
  output_ = register_module(
      "output", torch::nn::Conv1d(torch::nn::Conv1dOptions(channels[0], d, 3).padding(1)));
}

torch::Tensor CondMdiHeadImpl::denoise(const torch::Tensor& x_t, const torch::Tensor& t,
                                       const torch::Tensor& cond, const torch::Tensor& valid) {
  const auto& c = options.diffusion();
  const int64_t levels = static_cast<int64_t>(c.multipliers.size());
  const int64_t n = x_t.size(1), factor = int64_t{1} << (levels - 1);
  const int64_t padded = (n + factor - 1) / factor * factor;
  auto pad = [&](const torch::Tensor& x) {  // [B, C, N] -> [B, C, padded], zeros at the end
    return padded == n ? x : F::pad(x, F::PadFuncOptions({0, padded - n}));
  };
  auto z = pad(torch::cat({x_t, cond.to(x_t.scalar_type())}, 2).transpose(1, 2));
  std::vector<torch::Tensor> masks = {pad(valid.to(x_t.scalar_type()).unsqueeze(1))};
  for (int64_t i = 1; i < levels; ++i) {
    masks.push_back(F::max_pool1d(masks.back(), F::MaxPool1dFuncOptions(2).stride(2)));
  }
  // Time embedding: sinusoids of t -> MLP.
  auto i2 = torch::arange(0, c.width, 2, x_t.options().dtype(torch::kFloat64));
  auto angle = t.to(torch::kFloat64).unsqueeze(1) *
               torch::exp(i2 * (-std::log(10000.0) / static_cast<double>(c.width))).unsqueeze(0);
  auto sinus = torch::stack({torch::sin(angle), torch::cos(angle)}, 2)
                   .reshape({t.size(0), c.width})
                   .to(x_t.scalar_type());
  auto time = time2_->forward(F::silu(time1_->forward(sinus)));

  auto x = input_->forward(z) * masks[0];
  std::vector<torch::Tensor> skips;
  for (int64_t i = 0; i < levels; ++i) {
    x = down_[i]->as<UnetBlock>()->forward(x, time, masks[i]);
    skips.push_back(x);
    if (i + 1 < levels) x = downsample_[i]->as<torch::nn::Conv1d>()->forward(x) * masks[i + 1];
  }
  x = middle_->forward(x, time, masks[levels - 1]);
  for (int64_t j = 0; j < levels; ++j) {
    const int64_t i = levels - 1 - j;
    x = up_[j]->as<UnetBlock>()->forward(torch::cat({x, skips[i]}, 1), time, masks[i]);
    if (i > 0) {
      x = F::interpolate(x, F::InterpolateFuncOptions()
                                .scale_factor(std::vector<double>{2.0})
                                .mode(torch::kNearest)) *
          masks[i - 1];
      x = upsample_[j]->as<torch::nn::Conv1d>()->forward(x) * masks[i - 1];
    }
  }
  auto out = output_->forward(F::silu(output_norm_->forward(x, masks[0]))) * masks[0];
  return out.narrow(2, 0, n).transpose(1, 2);
}

ModelOutput CondMdiHeadImpl::forward_train(const torch::Tensor& h, const rig::MaskedBatch& batch,
                                           const torch::Tensor& target) {
  const auto& c = options.diffusion();
  const int64_t b = target.size(0);
  const auto valid3 = batch.valid.unsqueeze(2);
  auto x0 = torch::where(valid3, target, torch::zeros_like(target));
  auto t = torch::randint(c.diffusion_steps, {b}, torch::TensorOptions().dtype(torch::kLong));
  auto abar = alpha_bar_.index_select(0, t).to(x0.scalar_type()).view({b, 1, 1});
  auto noise = torch::randn_like(x0);
  auto x_t =
      torch::where(valid3, abar.sqrt() * x0 + (1 - abar).sqrt() * noise, torch::zeros_like(x0));
  // Classifier-free guidance: the keyposes (and mask) are dropped for some sequences.
  auto keep = (torch::rand({b}) >= c.uncond_prob).to(h.scalar_type()).view({b, 1, 1});
  ModelOutput out;
  out.p_pred = denoise(x_t, t, h * keep, batch.valid);
  return out;
}

torch::Tensor CondMdiHeadImpl::guided(const torch::Tensor& x_t, int64_t t,
                                      const torch::Tensor& cond, const torch::Tensor& valid) {
  const double g = options.diffusion().guidance;
  const int64_t b = x_t.size(0);
  if (g == 1.0) return denoise(x_t, torch::full({b}, t, torch::kLong), cond, valid);
  // Conditional and unconditional predictions in one batch.
  auto both = denoise(torch::cat({x_t, x_t}), torch::full({2 * b}, t, torch::kLong),
                      torch::cat({cond, torch::zeros_like(cond)}), torch::cat({valid, valid}));
  auto x0_cond = both.narrow(0, 0, b), x0_uncond = both.narrow(0, b, b);
  return x0_uncond + g * (x0_cond - x0_uncond);
}

ModelOutput CondMdiHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  const auto& c = options.diffusion();
  const auto valid3 = batch.valid.unsqueeze(2);
  const auto shape = batch.p_prev.sizes();
  auto generator = at::detail::createCPUGenerator(static_cast<uint64_t>(c.seed));
  auto noise = [&] {
    return torch::randn(shape, generator, batch.p_prev.options()).to(batch.p_prev.device());
  };
  auto x = torch::where(valid3, noise(), torch::zeros_like(batch.p_prev));
  const auto steps = respaced_timesteps(c.diffusion_steps, c.sample_steps);
  torch::Tensor x0;
  for (int64_t i = static_cast<int64_t>(steps.size()) - 1; i >= 0; --i) {
    x0 = guided(x, steps[i], h, batch.valid);
    if (i == 0) break;
    const double ab = alpha_bar_[steps[i]].item<double>();
    const double ab_prev = alpha_bar_[steps[i - 1]].item<double>();
    if (c.sampler == "ddim") {
      auto eps = (x - std::sqrt(ab) * x0) / std::sqrt(1 - ab);
      x = std::sqrt(ab_prev) * x0 + std::sqrt(1 - ab_prev) * eps;
    } else {
      // The posterior q(x_prev | x_t, x0) of the respaced chain.
      const double beta = 1 - ab / ab_prev;
      const double c0 = std::sqrt(ab_prev) * beta / (1 - ab);
      const double ct = std::sqrt(1 - beta) * (1 - ab_prev) / (1 - ab);
      const double var = beta * (1 - ab_prev) / (1 - ab);
      x = c0 * x0 + ct * x + std::sqrt(var) * noise();
    }
    x = torch::where(valid3, x, torch::zeros_like(x));
  }
  ModelOutput out;
  out.p_pred = x0;
  return out;
}

void CondMdiHeadImpl::pretty_print(std::ostream& stream) const {
  const auto& c = options.diffusion();
  stream << "CondMdiHead(H=" << options.hidden_dim() << ", D=" << options.layout().pose_dim
         << ", width=" << c.width << ", multipliers=[";
  for (size_t i = 0; i < c.multipliers.size(); ++i) stream << (i ? "," : "") << c.multipliers[i];
  stream << "], groups=" << c.groups << ", dropout=" << c.dropout << ", T=" << c.diffusion_steps
         << ", sampler=" << c.sampler << ", sample_steps=" << c.sample_steps
         << ", guidance=" << c.guidance << ", uncond_prob=" << c.uncond_prob << ")";
}

}  // namespace aislib::models

#pragma once
// CondMDI (Cohan et al. 2024, text conditioning removed) as a head: a conditional diffusion
// model over the whole sequence. With the `identity` encoder, h = S0 = the masked keyposes and
// the keypose mask, and the denoiser's input is the noisy sequence x_t concatenated with them.
//
//   Training (forward_train): t ~ U{0..T-1}, x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) eps, and
//     the denoiser predicts x0 (p_pred). The conditioning is dropped (zeroed) for a sequence with
//     probability uncond_prob, for classifier-free guidance. abar follows the cosine schedule
//     (Nichol & Dhariwal 2021).
//   Sampling (forward): from Gaussian noise, sample_steps evenly respaced steps of DDPM
//     (ancestral) or DDIM (eta = 0), x0 guided as x0_u + g (x0_c - x0_u). The noise comes from
//     a generator seeded with `seed`, so a forward pass is a deterministic function of the input.
//
// The denoiser is a 1-D U-Net over time: residual blocks with group norm (the second one
// adaptive: scale and shift from the time embedding), strided convolutions down, nearest
// upsampling up, skip connections. Group norm statistics and every convolution see real frames
// only (padding is masked to 0 after every layer), so padding never leaks into real frames.

#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <vector>

#include "aislib/models/head.h"

namespace aislib::models {

/// The cosine schedule: abar_t = f(t + 1) / f(0) for t = 0..T-1, f(u) = cos^2(((u / T) + s) /
/// (1 + s) * pi / 2), s = 0.008, with every beta_t = 1 - abar_t / abar_{t-1} clipped to 0.999.
/// Returns abar [T] (float64).
torch::Tensor cosine_alpha_bar(int64_t steps);

/// The sample_steps timesteps used to sample, increasing: round(i (T - 1) / (S - 1)).
std::vector<int64_t> respaced_timesteps(int64_t diffusion_steps, int64_t sample_steps);

/// Group norm whose statistics are taken over real frames only. x [B, C, N], mask [B, 1, N].
class MaskedGroupNormImpl : public torch::nn::Module {
 public:
  MaskedGroupNormImpl(int64_t groups, int64_t channels);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask);
  int64_t groups, channels;
  torch::Tensor weight, bias;
};
TORCH_MODULE(MaskedGroupNorm);

class UnetBlockImpl : public torch::nn::Module {
 public:
  UnetBlockImpl(int64_t in_channels, int64_t out_channels, int64_t time_dim, int64_t groups,
                double dropout);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& time,
                        const torch::Tensor& mask);

 private:
  double dropout_;
  MaskedGroupNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Conv1d conv1{nullptr}, conv2{nullptr}, skip{nullptr};
  torch::nn::Linear film{nullptr};
};
TORCH_MODULE(UnetBlock);

class CondMdiHeadImpl : public Head {
 public:
  explicit CondMdiHeadImpl(const HeadOptions& options);
  /// Samples (see above); p_pred = the sampled x0.
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  /// p_pred = the denoiser's x0 prediction from a noised target.
  ModelOutput forward_train(const torch::Tensor& h, const rig::MaskedBatch& batch,
                            const torch::Tensor& target) override;
  std::string name() const override { return "condmdi"; }
  void pretty_print(std::ostream& stream) const override;

  /// The denoiser: x_t [B, N, D], t [B] int64, cond [B, N, H], valid [B, N] -> x0 [B, N, D].
  torch::Tensor denoise(const torch::Tensor& x_t, const torch::Tensor& t, const torch::Tensor& cond,
                        const torch::Tensor& valid);

  HeadOptions options;

 private:
  torch::Tensor guided(const torch::Tensor& x_t, int64_t t, const torch::Tensor& cond,
                       const torch::Tensor& valid);
  torch::Tensor alpha_bar_;  // [T] float64, not a parameter
  torch::nn::Linear time1_{nullptr}, time2_{nullptr};
  torch::nn::Conv1d input_{nullptr}, output_{nullptr};
  torch::nn::ModuleList down_{nullptr}, downsample_{nullptr}, up_{nullptr}, upsample_{nullptr};
  UnetBlock middle_{nullptr};
  MaskedGroupNorm output_norm_{nullptr};
};
TORCH_MODULE(CondMdiHead);

}  // namespace aislib::models

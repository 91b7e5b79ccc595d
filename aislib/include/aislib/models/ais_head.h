#pragma once
// The AIS layer (paper eqs. alpha..blend): alpha = sigmoid(MLP^alpha(h)),
// p_interp = (1 - alpha) p_prev + alpha p_next, p_synth = MLP^synth(h), beta =
// sigmoid(MLP^beta(h)), p_pred = (1 - beta) p_interp + beta p_synth; per frame and per pose
// dimension (rotations are interpolated in the 6D space like every other slot). With
// HeadOptions::interpolation_prior (not in the paper) alpha = sigmoid(MLP^alpha(h) + logit(w_t)).
// With HeadOptions::residual_synthesis (not in the paper) p_synth = p_interp + MLP^synth(h).
// With a spline interpolation path (not in the paper) p_interp adds the keypose spline's offset
// from linear interpolation, scaled by gamma = 1 + MLP^gamma(h) with HeadOptions::spline_gate.

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class AisHeadImpl : public Head {
 public:
  explicit AisHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override { print_head(stream, "AisHead", options); }
  std::string name() const override { return "ais"; }

  HeadOptions options;
  Mlp mlp_alpha{nullptr};
  Mlp mlp_synth{nullptr};
  Mlp mlp_beta{nullptr};
  Mlp mlp_gamma{nullptr};  ///< HeadOptions::spline_gate only
};
TORCH_MODULE(AisHead);

}  // namespace aislib::models

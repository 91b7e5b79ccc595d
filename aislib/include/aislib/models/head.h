#pragma once
// The prediction head interface: hidden states h -> pose prediction p_pred, for one masked batch.
// Heads never see a config; builders (registry.h) make them from HeadOptions.

#include <torch/arg.h>
#include <torch/nn/module.h>

#include <ostream>
#include <string>
#include <vector>

#include "aislib/config/model_config.h"
#include "aislib/models/mlp.h"
#include "aislib/rig/keypose_spline.h"
#include "aislib/rig/masking.h"
#include "aislib/rig/schema.h"

namespace aislib::models {

/// A model's output. Every tensor is [B, N, D]; a diagnostic is undefined when the head has no
/// such quantity. Model::forward sets every tensor to 0 on padding frames.
struct ModelOutput {
  torch::Tensor p_pred;    ///< the prediction
  torch::Tensor alpha;     ///< learned interpolation weights, in [0, 1]
  torch::Tensor beta;      ///< learned blending gate, in [0, 1]
  torch::Tensor p_interp;  ///< the interpolation path (learned or fixed)
  torch::Tensor p_synth;   ///< the MLP path: synthesised pose (ais, direct, fixed_gate) or offset
};

/// Which slots of p are 6D rotation blocks; all others are linear (translations, scales, scalars).
struct PoseLayout {
  int64_t pose_dim = 0;
  std::vector<int64_t> rotation_offsets;  ///< first slot of every 6D block, increasing

  static PoseLayout from_schema(const rig::RigSchema& schema);
  /// Throws std::invalid_argument if a block leaves [0, pose_dim) or two blocks overlap.
  void validate() const;
};

struct HeadOptions {
  HeadOptions(int64_t hidden_dim, PoseLayout layout)
      : hidden_dim_(hidden_dim), layout_(std::move(layout)) {}
  /// H, the width of the encoder's hidden states.
  TORCH_ARG(int64_t, hidden_dim);
  /// D and the rotation blocks.
  TORCH_ARG(PoseLayout, layout);
  /// Shared by all the head's MLPs: number of linear layers, hidden width, activation, dropout.
  TORCH_ARG(int64_t, mlp_depth) = 2;
  TORCH_ARG(int64_t, mlp_width) = 256;
  /// leaky_relu, not relu: with relu the alpha MLP can die (every hidden unit inactive, alpha
  /// constant), docs/models.md.
  TORCH_ARG(std::string, mlp_activation) = "leaky_relu";
  TORCH_ARG(double, mlp_dropout) = 0.0;
  /// ais, interp_only, interp_offset: start at linear interpolation
  /// (config::HeadConfig::interpolation_prior).
  TORCH_ARG(bool, interpolation_prior) = false;
  /// ais: p_synth = p_interp + MLP^synth(h) instead of MLP^synth(h)
  /// (config::HeadConfig::synthesis = residual).
  TORCH_ARG(bool, residual_synthesis) = false;
  /// ais, interp_only, interp_offset: the interpolation path is the learned linear interpolation
  /// plus the keypose spline's offset from linear interpolation (interpolation_path;
  /// config::HeadConfig::interpolation = spline | spline_incoming | spline_blender).
  TORCH_ARG(bool, spline_interpolation) = false;
  /// The tangents of that spline.
  TORCH_ARG(rig::TangentMode, spline_tangents) = rig::TangentMode::kAuto;
  /// ais: the spline's offset scaled by gamma = 1 + MLP^gamma(h) (config::HeadConfig::spline_gate).
  TORCH_ARG(bool, spline_gate) = false;
  /// The settings of the diffusion head (condmdi); other heads ignore them.
  TORCH_ARG(config::DiffusionConfig, diffusion) = {};
};

class Head : public torch::nn::Module {
 public:
  /// h [B, N, H] (0 on padding); from `batch`: p_prev, p_next [B, N, D], w [B, N], keymask and
  /// valid [B, N] bool. Returns p_pred and the head's diagnostics, all [B, N, D].
  virtual ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) = 0;
  /// The prediction the training loss compares with `target` [B, N, D]. Deterministic heads
  /// ignore the target (the default: forward). A generative head whose objective needs the
  /// ground truth overrides it (condmdi: noises the target and predicts x0 back).
  virtual ModelOutput forward_train(const torch::Tensor& h, const rig::MaskedBatch& batch,
                                    const torch::Tensor& target) {
    (void)target;
    return forward(h, batch);
  }
  /// The registry name of the head ("ais", "direct", ...).
  virtual std::string name() const = 0;
};

/// The options of one of the head's MLPs: H -> D with the shared depth, width, activation.
MlpOptions head_mlp_options(const HeadOptions& options);

/// "<Name>(H=.., D=.. with R 6D blocks, mlp: depth=.., width=.., activation=.., dropout=..)".
void print_head(std::ostream& stream, const std::string& name, const HeadOptions& options);

/// The interpolation prior (HeadOptions::interpolation_prior): logit(w_t) [B, N, 1], clamped
/// (w = 0 at keyposes, where p_prev = p_next and alpha does not matter), to add to alpha's logits
/// so that alpha = w_t where the MLP outputs 0.
torch::Tensor interpolation_prior_logits(const rig::MaskedBatch& batch, torch::ScalarType type);

/// The interpolation path at weights alpha ([B, N, D] or [B, N, 1]): lerp_keyposes(p_prev, p_next,
/// alpha), plus, with options.spline_interpolation(), the offset of the keyposes' spline
/// (rig::keypose_spline with options.spline_tangents()) from their linear interpolation at w_t,
/// so that alpha = w_t (the interpolation prior's start) gives the spline. [B, N, D].
/// `gamma` ([B, N, D], optional) scales that offset (HeadOptions::spline_gate).
torch::Tensor interpolation_path(const rig::MaskedBatch& batch, const torch::Tensor& alpha,
                                 const HeadOptions& options, const torch::Tensor& gamma = {});

/// Sets the last linear layer of `mlp` to weights 0 and biases `bias`: at initialisation its
/// output is the constant `bias` (the interpolation prior's starting point).
void zero_last_layer(Mlp& mlp, double bias = 0.0);

/// p_prev + a * (p_next - p_prev): the paper's (1 - a) p_prev + a p_next, written so that it is
/// exactly p_prev where p_prev == p_next (at keyposes), whatever a. a broadcasts ([B,N,D] or
/// [B,N,1]).
torch::Tensor lerp_keyposes(const torch::Tensor& p_prev, const torch::Tensor& p_next,
                            const torch::Tensor& a);

}  // namespace aislib::models

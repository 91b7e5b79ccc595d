#pragma once
// Model = Encoder + Head: S0 -> h -> p_pred. The encoder never knows which head it feeds.

#include <torch/arg.h>
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aislib/models/encoder.h"
#include "aislib/models/head.h"
#include "aislib/rig/masking.h"

namespace aislib::models {

struct ModelOptions {
  /// Write the input keyposes back into p_pred at key frames, so that they are reproduced exactly
  /// (default on: animators' keys must not move).
  TORCH_ARG(bool, enforce_keyposes) = true;
  /// Append the time features [w_t, log(1 + r(t) - l(t)) / 4] to S0 before the encoder (which is
  /// then built for D + 3 inputs). See config::ModelConfig::time_features.
  TORCH_ARG(bool, time_features) = false;
  /// Slots of p predicted by interpolation alone, p_prev + w (p_next - p_prev), whatever the head
  /// says; the encoder reads 0 there. For controllers constant in the training data
  /// (rig::Normalizer::constant_slots): the network never saw them move, and their values at test
  /// time must not reach the other slots. Increasing slot indices; empty: the model is unchanged.
  TORCH_ARG(std::vector<int64_t>, interpolated) = {};
  /// The `interpolated` slots follow the keyposes' spline with these tangents instead of linear
  /// interpolation: the fixed path of a head that starts at a spline (config::HeadConfig::
  /// interpolation), so that such a model starts at the spline on every slot.
  TORCH_ARG(std::optional<rig::TangentMode>, interpolated_spline) = std::nullopt;
  /// Slots re-centred on their mean over the window's keyposes: that mean is subtracted from the
  /// keyposes, p_prev, p_next (and the training target) before the encoder and head, and added back
  /// to p_pred. CITL's "sequence re-centred on the mean keyframe root" (config::ModelConfig::recentre,
  /// the translation slots); interpolating heads are unchanged by it, a direct head then predicts
  /// positions relative to the keys instead of to the window's first frame. Increasing slot indices.
  TORCH_ARG(std::vector<int64_t>, recentred) = {};
};

/// The number of time features ModelOptions::time_features appends to S0.
constexpr int64_t kTimeFeatures = 2;

/// s0 [B, N, D+1] (the batch's, or a copy with some slots zeroed) with the time features of
/// `batch` appended: [B, N, D+1+kTimeFeatures].
torch::Tensor with_time_features(const torch::Tensor& s0, const rig::MaskedBatch& batch);

class ModelImpl : public torch::nn::Module {
 public:
  /// `encoder->output_dim()` must equal the head's hidden width (the builder guarantees it).
  ModelImpl(std::shared_ptr<Encoder> encoder, std::shared_ptr<Head> head,
            const ModelOptions& options = {});

  /// batch.s0 [B, N, D+1], p_prev/p_next [B, N, D], w/keymask/valid [B, N], lengths [B].
  /// Returns p_pred [B, N, D] and the head's diagnostics; every output is 0 on padding frames.
  /// Throws std::invalid_argument naming the tensor on a shape mismatch.
  ModelOutput forward(const rig::MaskedBatch& batch);
  /// The training prediction: as forward, but the head sees the ground truth target [B, N, D]
  /// (Head::forward_train). The same as forward for every deterministic head. The trainer calls
  /// this; evaluation calls forward.
  ModelOutput forward_train(const rig::MaskedBatch& batch, const torch::Tensor& target);

  std::shared_ptr<Encoder> encoder;
  std::shared_ptr<Head> head;
  ModelOptions options;

  void pretty_print(std::ostream& stream) const override;

 private:
  ModelOutput run(const rig::MaskedBatch& batch, const torch::Tensor* target);
};
TORCH_MODULE(Model);

/// Number of scalar parameters (trainable or not) of a module and its children.
int64_t count_parameters(const torch::nn::Module& module);

/// The architecture (torch's module tree) followed by a table of parameter counts for every
/// submodule, indented by depth, and the total.
std::string summarize(const ModelImpl& model);

/// Rotation slots mapped back to valid rotations (6D -> Gram–Schmidt -> 6D); other slots
/// unchanged. Use before export: a prediction's 6D blocks need not be orthonormal. p [..., D].
torch::Tensor to_valid_rotations(const torch::Tensor& p, const PoseLayout& layout);

}  // namespace aislib::models

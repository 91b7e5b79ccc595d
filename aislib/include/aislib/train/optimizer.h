#pragma once
// The training optimizer: Adam or AdamW with every parameter's update fused into one pass.

#include <torch/optim/adam.h>
#include <torch/optim/adamw.h>

#include <memory>

#include "aislib/train/config.h"

namespace aislib::models {
class ModelImpl;
}

namespace aislib::train {

class PoseLossImpl;

/// torch::optim::Adam / AdamW with the same options, state (AdamParamState / AdamWParamState) and
/// serialisation, so checkpoints and `state.pt` files are interchangeable with torch's. Each
/// float32 CPU parameter is updated in one pass over its elements, split over torch's threads:
/// moments, bias-corrected step and parameter together, where torch runs about six tensor ops.
/// It computes the same float expressions in the same order as torch, so the results agree to
/// float rounding (tests/cpp/test_train.cpp compares them). Other dtypes, devices, sparse
/// gradients and amsgrad take torch's own step.
template <typename Base>
class FusedAdamT : public Base {
 public:
  using Base::Base;
  torch::Tensor step(torch::optim::Optimizer::LossClosure closure = nullptr) override;
};
using FusedAdam = FusedAdamT<torch::optim::Adam>;
using FusedAdamW = FusedAdamT<torch::optim::AdamW>;

/// The optimizer a config asks for (`adam` or `adamw`), over the model's parameters and, in a
/// group of its own without weight decay, the loss's sigma_d.
std::unique_ptr<torch::optim::Optimizer> make_optimizer(const OptimConfig& config,
                                                        models::ModelImpl& model,
                                                        PoseLossImpl& loss);

/// Drops every parameter's gradient (torch's zero_grad fills them with zeros instead): backward
/// then hands its gradient buffers over rather than adding them into zeroed ones.
void clear_gradients(torch::optim::Optimizer& optimizer);

}  // namespace aislib::train

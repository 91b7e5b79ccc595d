#pragma once
// The small MLP every head uses (the paper's MLP^alpha, MLP^synth, MLP^beta and the offsets).

#include <torch/arg.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <string>
#include <vector>

namespace aislib::models {

/// Names accepted by MlpOptions::activation: relu, gelu, leaky_relu, silu, tanh, elu.
const std::vector<std::string>& mlp_activation_names();

struct MlpOptions {
  MlpOptions(int64_t in_features, int64_t out_features)
      : in_features_(in_features), out_features_(out_features) {}
  /// Input width (the encoder's H).
  TORCH_ARG(int64_t, in_features);
  /// Output width (D for every head).
  TORCH_ARG(int64_t, out_features);
  /// Number of linear layers; 1 is a single linear map, depth-1 hidden layers otherwise.
  TORCH_ARG(int64_t, depth) = 2;
  /// Width of every hidden layer.
  TORCH_ARG(int64_t, width) = 256;
  /// Activation after every hidden layer (not after the last); see mlp_activation_names().
  TORCH_ARG(std::string, activation) = "relu";
  /// Dropout after every hidden activation.
  TORCH_ARG(double, dropout) = 0.0;
};

/// x [..., in_features] -> [..., out_features]. No activation on the output: heads apply their
/// own (sigmoid for alpha/beta, none for poses and offsets).
class MlpImpl : public torch::nn::Module {
 public:
  explicit MlpImpl(const MlpOptions& options);
  torch::Tensor forward(const torch::Tensor& x);
  /// The last linear layer (tests zero it to get a zero offset).
  torch::nn::Module& last_layer();
  /// Linear layer i (0 = the input layer) and the number of linear layers.
  torch::nn::Linear layer(size_t i) const;
  size_t num_layers() const { return layers_->size(); }
  /// The hidden activation (fused heads apply it to several MLPs' first layers at once).
  torch::Tensor activate(const torch::Tensor& x) const { return activation_(x); }
  /// The rest of forward() after layer 0: y is layer 0's output, already activated when there
  /// are more layers (forward(x) == forward_tail(activate(layer(0)(x))) for depth >= 2).
  torch::Tensor forward_tail(const torch::Tensor& y);
  void pretty_print(std::ostream& stream) const override;

  MlpOptions options;

 private:
  torch::nn::ModuleList layers_{nullptr};
  torch::Tensor (*activation_)(const torch::Tensor&) = nullptr;
};
TORCH_MODULE(Mlp);

}  // namespace aislib::models

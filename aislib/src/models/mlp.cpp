#include "aislib/models/mlp.h"

#include "aislib/models/threaded_gemm.h"

#include <torch/nn/functional/dropout.h>
#include <torch/nn/modules/linear.h>

#include <stdexcept>
#include <utility>

namespace aislib::models {
namespace {

using Activation = torch::Tensor (*)(const torch::Tensor&);

torch::Tensor relu(const torch::Tensor& x) { return torch::relu(x); }
torch::Tensor gelu(const torch::Tensor& x) { return torch::gelu(x); }
torch::Tensor leaky_relu(const torch::Tensor& x) { return torch::leaky_relu(x, 0.01); }
torch::Tensor silu(const torch::Tensor& x) { return torch::silu(x); }
torch::Tensor tanh_(const torch::Tensor& x) { return torch::tanh(x); }
torch::Tensor elu(const torch::Tensor& x) { return torch::elu(x); }

// A table, not an if/else chain: the names listed to users are exactly the ones accepted.
const std::vector<std::pair<std::string, Activation>>& activation_table() {
  static const std::vector<std::pair<std::string, Activation>> table = {
      {"relu", relu}, {"gelu", gelu},  {"leaky_relu", leaky_relu},
      {"silu", silu}, {"tanh", tanh_}, {"elu", elu}};
  return table;
}

}  // namespace

const std::vector<std::string>& mlp_activation_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& [name, fn] : activation_table()) out.push_back(name);
    return out;
  }();
  return names;
}

MlpImpl::MlpImpl(const MlpOptions& options_) : options(options_) {
  if (options.depth() < 1) throw std::invalid_argument("MLP depth must be >= 1");
  for (const auto& [name, fn] : activation_table()) {
    if (name == options.activation()) activation_ = fn;
  }
  if (activation_ == nullptr) {
    std::string known;
    for (const auto& n : mlp_activation_names()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown MLP activation '" + options.activation() +
                                "' (known: " + known + ")");
  }
  layers_ = register_module("layers", torch::nn::ModuleList());
  int64_t in = options.in_features();
  for (int64_t i = 0; i + 1 < options.depth(); ++i) {
    layers_->push_back(torch::nn::Linear(in, options.width()));
    in = options.width();
  }
  layers_->push_back(torch::nn::Linear(in, options.out_features()));
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = x;
  const size_t n = layers_->size();
  for (size_t i = 0; i < n; ++i) {
    {
      auto* l = layers_[i]->as<torch::nn::Linear>();
      y = linear(y, l->weight, l->bias);
    }
    if (i + 1 < n) {
      y = activation_(y);
      if (options.dropout() > 0) y = torch::dropout(y, options.dropout(), is_training());
    }
  }
  return y;
}

torch::Tensor MlpImpl::forward_tail(const torch::Tensor& first) {
  torch::Tensor y = first;
  const size_t n = layers_->size();
  if (n == 1) return y;
  if (options.dropout() > 0) y = torch::dropout(y, options.dropout(), is_training());
  for (size_t i = 1; i < n; ++i) {
    {
      auto* l = layers_[i]->as<torch::nn::Linear>();
      y = linear(y, l->weight, l->bias);
    }
    if (i + 1 < n) {
      y = activation_(y);
      if (options.dropout() > 0) y = torch::dropout(y, options.dropout(), is_training());
    }
  }
  return y;
}

torch::nn::Linear MlpImpl::layer(size_t i) const {
  return torch::nn::Linear(layers_->ptr<torch::nn::LinearImpl>(i));
}

torch::nn::Module& MlpImpl::last_layer() { return *layers_[layers_->size() - 1]; }

void MlpImpl::pretty_print(std::ostream& stream) const {
  stream << "Mlp(" << options.in_features() << " -> " << options.out_features()
         << ", depth=" << options.depth() << ", width=" << options.width()
         << ", activation=" << options.activation() << ", dropout=" << options.dropout() << ")";
}

}  // namespace aislib::models

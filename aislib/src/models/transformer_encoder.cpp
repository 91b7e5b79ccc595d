#include "aislib/models/transformer_encoder.h"

#include <torch/nn/modules/transformerlayer.h>

#include <cmath>
#include <stdexcept>

namespace aislib::models {

torch::Tensor sinusoidal_positions(int64_t n, int64_t width, torch::TensorOptions options) {
  auto t = torch::arange(n, options.dtype(torch::kFloat64)).unsqueeze(1);  // [n, 1]
  auto i2 = torch::arange(0, width, 2, options.dtype(torch::kFloat64));    // [width/2]
  auto angle = t * torch::exp(i2 * (-std::log(10000.0) / static_cast<double>(width)));
  auto pe = torch::stack({torch::sin(angle), torch::cos(angle)}, 2).reshape({n, width});
  return pe.to(options.has_dtype() ? c10::typeMetaToScalarType(options.dtype()) : torch::kFloat32);
}

TransformerEncoderImpl::TransformerEncoderImpl(const TransformerEncoderOptions& options_)
    : options(options_) {
  if (options.width() % options.heads() != 0) {
    throw std::invalid_argument("TransformerEncoder: width " + std::to_string(options.width()) +
                                " is not divisible by heads " + std::to_string(options.heads()));
  }
  if (options.positions() == PositionEncoding::kSinusoidal && options.width() % 2 != 0) {
    throw std::invalid_argument("TransformerEncoder: sinusoidal positions need an even width");
  }
  input_ = register_module("input", torch::nn::Linear(options.input_dim(), options.width()));
  if (options.positions() == PositionEncoding::kLearned) {
    position_table_ =
        register_module("positions", torch::nn::Embedding(options.max_length(), options.width()));
  }
  layers_ = register_module("layers", torch::nn::ModuleList());
  for (int64_t i = 0; i < options.layers(); ++i) {
    auto layer_options = torch::nn::TransformerEncoderLayerOptions(options.width(), options.heads())
                             .dim_feedforward(options.feedforward())
                             .dropout(options.dropout());
    if (options.gelu()) layer_options.activation(torch::kGELU);
    layers_->push_back(torch::nn::TransformerEncoderLayer(layer_options));
  }
}

torch::Tensor TransformerEncoderImpl::forward(const torch::Tensor& s0,
                                              const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("TransformerEncoder: expected S0 [B, N, " +
                                std::to_string(options.input_dim()) + "], got " +
                                c10::str(s0.sizes()));
  }
  const int64_t n = s0.size(1);
  auto valid =
      torch::arange(n, lengths.options().dtype(torch::kLong).device(s0.device())).unsqueeze(0) <
      lengths.to(s0.device()).unsqueeze(1);  // [B, N]
  torch::Tensor x = input_->forward(s0);
  if (options.positions() == PositionEncoding::kLearned) {
    if (n > options.max_length()) {
      throw std::invalid_argument("TransformerEncoder: sequence of " + std::to_string(n) +
                                  " frames exceeds max_length " +
                                  std::to_string(options.max_length()));
    }
    x = x + position_table_->weight.narrow(0, 0, n).unsqueeze(0);
  } else {
    x = x + sinusoidal_positions(n, options.width(), x.options()).unsqueeze(0);
  }
  x = x.transpose(0, 1);  // torch's layers are sequence-first: [N, B, H]
  const auto key_padding = ~valid;
  for (const auto& layer : *layers_) {
    x = layer->as<torch::nn::TransformerEncoderLayer>()->forward(x, {}, key_padding);
  }
  x = x.transpose(0, 1);
  return torch::where(valid.unsqueeze(2), x, torch::zeros_like(x));
}

void TransformerEncoderImpl::pretty_print(std::ostream& stream) const {
  stream << "TransformerEncoder(input=" << options.input_dim() << ", width=" << options.width()
         << ", layers=" << options.layers() << ", heads=" << options.heads()
         << ", feedforward=" << options.feedforward() << ", dropout=" << options.dropout()
         << ", positions="
         << (options.positions() == PositionEncoding::kLearned ? "learned" : "sinusoidal")
         << ", activation=" << (options.gelu() ? "gelu" : "relu") << ")";
}

}  // namespace aislib::models

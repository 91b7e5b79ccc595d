#include "aislib/models/bilstm_encoder.h"

#include <torch/nn/functional/dropout.h>

#include <stdexcept>

namespace aislib::models {

torch::Tensor reverse_within_lengths(const torch::Tensor& x, const torch::Tensor& lengths) {
  const int64_t n = x.size(1);
  auto t = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(x.device()))
               .unsqueeze(0);                                       // [1, N]
  auto len = lengths.to(torch::kLong).to(x.device()).unsqueeze(1);  // [B, 1]
  auto index = torch::where(t < len, len - 1 - t, t);               // [B, N]
  return x.gather(1, index.unsqueeze(2).expand_as(x));
}

BiLstmEncoderImpl::BiLstmEncoderImpl(const BiLstmEncoderOptions& options_) : options(options_) {
  if (options.input_dim() < 1 || options.hidden() < 1 || options.layers() < 1) {
    throw std::invalid_argument("BiLstmEncoder: input_dim, hidden and layers must be >= 1");
  }
  int64_t in = options.input_dim();
  if (options.input_projection() > 0) {
    projection_ = register_module(
        "projection", torch::nn::Linear(options.input_dim(), options.input_projection()));
    in = options.input_projection();
  }
  forward_lstm = register_module("forward_lstm", torch::nn::ModuleList());
  backward_lstm = register_module("backward_lstm", torch::nn::ModuleList());
  for (int64_t l = 0; l < options.layers(); ++l) {
    const auto lstm_options = torch::nn::LSTMOptions(in, options.hidden()).batch_first(true);
    forward_lstm->push_back(torch::nn::LSTM(lstm_options));
    backward_lstm->push_back(torch::nn::LSTM(lstm_options));
    in = 2 * options.hidden();
  }
}

torch::Tensor BiLstmEncoderImpl::forward(const torch::Tensor& s0, const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("BiLstmEncoder: expected S0 [B, N, " +
                                std::to_string(options.input_dim()) + "], got " +
                                c10::str(s0.sizes()));
  }
  torch::Tensor x = projection_ ? projection_->forward(s0) : s0;
  for (int64_t l = 0; l < options.layers(); ++l) {
    // torch's semantics: dropout on the outputs of every layer but the last.
    if (l > 0 && options.dropout() > 0) x = torch::dropout(x, options.dropout(), is_training());
    auto fw = std::get<0>(forward_lstm[l]->as<torch::nn::LSTM>()->forward(x));
    auto bw = std::get<0>(
        backward_lstm[l]->as<torch::nn::LSTM>()->forward(reverse_within_lengths(x, lengths)));
    x = torch::cat({fw, reverse_within_lengths(bw, lengths)}, 2);
  }
  const int64_t n = s0.size(1);
  auto valid = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(s0.device()))
                   .unsqueeze(0) < lengths.to(torch::kLong).to(s0.device()).unsqueeze(1);
  return torch::where(valid.unsqueeze(2), x, torch::zeros_like(x));
}

void BiLstmEncoderImpl::pretty_print(std::ostream& stream) const {
  stream << "BiLstmEncoder(input=" << options.input_dim() << ", hidden=" << options.hidden()
         << "x2, layers=" << options.layers() << ", dropout=" << options.dropout()
         << ", input_projection=" << options.input_projection() << ")";
}

}  // namespace aislib::models

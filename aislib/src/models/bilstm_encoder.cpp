#include "aislib/models/bilstm_encoder.h"

#include <torch/nn/utils/rnn.h>

#include <stdexcept>

namespace aislib::models {

BiLstmEncoderImpl::BiLstmEncoderImpl(const BiLstmEncoderOptions& options_) : options(options_) {
  if (options.input_dim() < 1 || options.hidden() < 1 || options.layers() < 1) {
    throw std::invalid_argument("BiLstmEncoder: input_dim, hidden and layers must be >= 1");
  }
  int64_t lstm_in = options.input_dim();
  if (options.input_projection() > 0) {
    projection_ = register_module(
        "projection", torch::nn::Linear(options.input_dim(), options.input_projection()));
    lstm_in = options.input_projection();
  }
  lstm_ = register_module(
      "lstm", torch::nn::LSTM(torch::nn::LSTMOptions(lstm_in, options.hidden())
                                  .num_layers(options.layers())
                                  .dropout(options.layers() > 1 ? options.dropout() : 0.0)
                                  .bidirectional(true)
                                  .batch_first(true)));
}

torch::Tensor BiLstmEncoderImpl::forward(const torch::Tensor& s0, const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("BiLstmEncoder: expected S0 [B, N, " +
                                std::to_string(options.input_dim()) + "], got " +
                                c10::str(s0.sizes()));
  }
  const int64_t n = s0.size(1);
  torch::Tensor x = projection_ ? projection_->forward(s0) : s0;
  // Packing reorders the batch by length and restores the order on unpacking.
  auto packed = torch::nn::utils::rnn::pack_padded_sequence(x, lengths.to(torch::kCPU),
                                                            /*batch_first=*/true,
                                                            /*enforce_sorted=*/false);
  auto out = std::get<0>(lstm_->forward_with_packed_input(packed));
  return std::get<0>(torch::nn::utils::rnn::pad_packed_sequence(out, /*batch_first=*/true,
                                                                /*padding_value=*/0.0, n));
}

void BiLstmEncoderImpl::pretty_print(std::ostream& stream) const {
  stream << "BiLstmEncoder(input=" << options.input_dim() << ", hidden=" << options.hidden()
         << "x2, layers=" << options.layers() << ", dropout=" << options.dropout()
         << ", input_projection=" << options.input_projection() << ")";
}

}  // namespace aislib::models

#include "aislib/models/identity_encoder.h"

#include <stdexcept>

namespace aislib::models {

torch::Tensor IdentityEncoderImpl::forward(const torch::Tensor& s0, const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != input_dim_) {
    throw std::invalid_argument("IdentityEncoder: expected S0 [B, N, " +
                                std::to_string(input_dim_) + "], got " + c10::str(s0.sizes()));
  }
  auto t =
      torch::arange(s0.size(1), torch::TensorOptions().dtype(torch::kLong).device(s0.device()));
  auto valid = t.unsqueeze(0) < lengths.to(s0.device()).to(torch::kLong).unsqueeze(1);
  return torch::where(valid.unsqueeze(2), s0, torch::zeros_like(s0));
}

}  // namespace aislib::models

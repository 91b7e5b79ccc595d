#pragma once
// The identity encoder: h = S0 (H = D + 1), no parameters. S0 is exactly CondMDI's conditioning,
// the masked keyposes and the keypose mask, so the diffusion head sees the keyposes unchanged.

#include <torch/arg.h>
#include <torch/nn/pimpl.h>

#include "aislib/models/encoder.h"

namespace aislib::models {

class IdentityEncoderImpl : public Encoder {
 public:
  explicit IdentityEncoderImpl(int64_t input_dim) : input_dim_(input_dim) {}
  /// s0 with padding frames set to 0.
  torch::Tensor forward(const torch::Tensor& s0, const torch::Tensor& lengths) override;
  int64_t output_dim() const override { return input_dim_; }
  std::string name() const override { return "identity"; }
  void pretty_print(std::ostream& stream) const override {
    stream << "IdentityEncoder(H=" << input_dim_ << ")";
  }

 private:
  int64_t input_dim_;
};
TORCH_MODULE(IdentityEncoder);

}  // namespace aislib::models

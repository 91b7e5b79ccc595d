#pragma once
// Interpolation+offset: p_pred = p_interp + p_synth (learned alpha, no gate).

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class InterpOffsetHeadImpl : public Head {
 public:
  explicit InterpOffsetHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "InterpOffsetHead", options);
  }
  std::string name() const override { return "interp_offset"; }

  HeadOptions options;
  Mlp mlp_alpha{nullptr};
  Mlp mlp_synth{nullptr};
};
TORCH_MODULE(InterpOffsetHead);

}  // namespace aislib::models

#pragma once
// Interpolation-only: p_pred = p_interp with the learned alpha of the AIS layer.

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class InterpOnlyHeadImpl : public Head {
 public:
  explicit InterpOnlyHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "InterpOnlyHead", options);
  }
  std::string name() const override { return "interp_only"; }

  HeadOptions options;
  Mlp mlp_alpha{nullptr};
};
TORCH_MODULE(InterpOnlyHead);

}  // namespace aislib::models

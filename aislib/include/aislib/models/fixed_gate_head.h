#pragma once
// Fixed gate: p_pred = 0.5 p_interp + 0.5 p_synth (learned alpha, constant beta = 0.5,
// reported as the beta diagnostic).

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class FixedGateHeadImpl : public Head {
 public:
  explicit FixedGateHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "FixedGateHead", options);
  }
  std::string name() const override { return "fixed_gate"; }

  HeadOptions options;
  Mlp mlp_alpha{nullptr};
  Mlp mlp_synth{nullptr};
};
TORCH_MODULE(FixedGateHead);

}  // namespace aislib::models

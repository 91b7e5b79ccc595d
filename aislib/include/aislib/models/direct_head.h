#pragma once
// Direct synthesis: p_pred = p_synth = MLP^synth(h). Ignores p_prev and p_next.

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class DirectHeadImpl : public Head {
 public:
  explicit DirectHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "DirectHead", options);
  }
  std::string name() const override { return "direct"; }

  HeadOptions options;
  Mlp mlp_synth{nullptr};
};
TORCH_MODULE(DirectHead);

}  // namespace aislib::models

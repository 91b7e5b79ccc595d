#pragma once
// Previous+offset: the last input keypose plus a learned offset: p_pred = p_prev + MLP(h).

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class PreviousOffsetHeadImpl : public Head {
 public:
  explicit PreviousOffsetHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "PreviousOffsetHead", options);
  }
  std::string name() const override { return "previous_offset"; }

  HeadOptions options;
  Mlp mlp_offset{nullptr};
};
TORCH_MODULE(PreviousOffsetHead);

}  // namespace aislib::models

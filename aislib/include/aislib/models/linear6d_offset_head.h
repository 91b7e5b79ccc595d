#pragma once
// Linear6D+offset: fixed linear interpolation of every slot (rotations in the 6D space,
// translations and scales linearly) at w_t, plus a learned offset: p_pred = lerp(p_prev, p_next, w)
// + MLP(h).

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

class Linear6dOffsetHeadImpl : public Head {
 public:
  explicit Linear6dOffsetHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "Linear6dOffsetHead", options);
  }
  std::string name() const override { return "linear6d_offset"; }

  HeadOptions options;
  Mlp mlp_offset{nullptr};
};
TORCH_MODULE(Linear6dOffsetHead);

}  // namespace aislib::models

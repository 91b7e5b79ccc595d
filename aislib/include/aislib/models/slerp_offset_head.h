#pragma once
// SLERP+offset: a fixed interpolation at w_t, plus a learned offset: p_pred = p_interp + MLP(h).
// p_interp interpolates every 6D rotation block by quaternion SLERP (6D -> quaternion -> SLERP ->
// 6D, shortest path) and every other slot linearly.

#include <torch/nn/pimpl.h>

#include "aislib/models/head.h"
#include "aislib/models/mlp.h"

namespace aislib::models {

/// The fixed SLERP interpolation alone: p_prev, p_next [B, N, D], w [B, N] -> [B, N, D].
torch::Tensor slerp_keyposes(const torch::Tensor& p_prev, const torch::Tensor& p_next,
                             const torch::Tensor& w, const PoseLayout& layout);

class SlerpOffsetHeadImpl : public Head {
 public:
  explicit SlerpOffsetHeadImpl(const HeadOptions& options);
  ModelOutput forward(const torch::Tensor& h, const rig::MaskedBatch& batch) override;
  void pretty_print(std::ostream& stream) const override {
    print_head(stream, "SlerpOffsetHead", options);
  }
  std::string name() const override { return "slerp_offset"; }

  HeadOptions options;
  Mlp mlp_offset{nullptr};
};
TORCH_MODULE(SlerpOffsetHead);

}  // namespace aislib::models

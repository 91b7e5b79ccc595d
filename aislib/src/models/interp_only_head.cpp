#include "aislib/models/interp_only_head.h"

namespace aislib::models {

InterpOnlyHeadImpl::InterpOnlyHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_alpha = register_module("mlp_alpha", Mlp(head_mlp_options(options)));
}

ModelOutput InterpOnlyHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  out.alpha = torch::sigmoid(mlp_alpha->forward(h));
  out.p_interp = lerp_keyposes(batch.p_prev, batch.p_next, out.alpha);
  out.p_pred = out.p_interp;
  return out;
}

}  // namespace aislib::models

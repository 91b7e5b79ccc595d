#include "aislib/models/interp_only_head.h"

namespace aislib::models {

InterpOnlyHeadImpl::InterpOnlyHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_alpha = register_module("mlp_alpha", Mlp(head_mlp_options(options)));
  if (options.interpolation_prior()) zero_last_layer(mlp_alpha);  // alpha = w_t
}

ModelOutput InterpOnlyHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  auto a = mlp_alpha->forward(h);
  if (options.interpolation_prior()) a = a + interpolation_prior_logits(batch, a.scalar_type());
  out.alpha = torch::sigmoid(a);
  out.p_interp = interpolation_path(batch, out.alpha, options);
  out.p_pred = out.p_interp;
  return out;
}

}  // namespace aislib::models

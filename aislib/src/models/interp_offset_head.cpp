#include "aislib/models/interp_offset_head.h"

namespace aislib::models {

InterpOffsetHeadImpl::InterpOffsetHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_alpha = register_module("mlp_alpha", Mlp(head_mlp_options(options)));
  mlp_synth = register_module("mlp_synth", Mlp(head_mlp_options(options)));
  if (options.interpolation_prior()) {
    zero_last_layer(mlp_alpha);  // alpha = w_t
    zero_last_layer(mlp_synth);  // offset 0
  }
}

ModelOutput InterpOffsetHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  auto a = mlp_alpha->forward(h);
  if (options.interpolation_prior()) a = a + interpolation_prior_logits(batch, a.scalar_type());
  out.alpha = torch::sigmoid(a);
  out.p_interp = interpolation_path(batch, out.alpha, options);
  out.p_synth = mlp_synth->forward(h);
  out.p_pred = out.p_interp + out.p_synth;
  return out;
}

}  // namespace aislib::models

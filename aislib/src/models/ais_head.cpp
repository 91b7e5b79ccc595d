#include "aislib/models/ais_head.h"

namespace aislib::models {

AisHeadImpl::AisHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_alpha = register_module("mlp_alpha", Mlp(head_mlp_options(options)));
  mlp_synth = register_module("mlp_synth", Mlp(head_mlp_options(options)));
  mlp_beta = register_module("mlp_beta", Mlp(head_mlp_options(options)));
}

ModelOutput AisHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  out.alpha = torch::sigmoid(mlp_alpha->forward(h));
  out.p_interp = lerp_keyposes(batch.p_prev, batch.p_next, out.alpha);
  out.p_synth = mlp_synth->forward(h);
  out.beta = torch::sigmoid(mlp_beta->forward(h));
  out.p_pred = lerp_keyposes(out.p_interp, out.p_synth, out.beta);
  return out;
}

}  // namespace aislib::models

#include "aislib/models/direct_head.h"

namespace aislib::models {

DirectHeadImpl::DirectHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_synth = register_module("mlp_synth", Mlp(head_mlp_options(options)));
}

ModelOutput DirectHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  out.p_synth = mlp_synth->forward(h);
  out.p_pred = out.p_synth;
  return out;
}

}  // namespace aislib::models

#include "aislib/models/linear6d_offset_head.h"

namespace aislib::models {

Linear6dOffsetHeadImpl::Linear6dOffsetHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_offset = register_module("mlp_offset", Mlp(head_mlp_options(options)));
}

ModelOutput Linear6dOffsetHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  out.p_interp = lerp_keyposes(batch.p_prev, batch.p_next, batch.w.unsqueeze(-1));
  out.p_synth = mlp_offset->forward(h);
  out.p_pred = out.p_interp + out.p_synth;
  return out;
}

}  // namespace aislib::models

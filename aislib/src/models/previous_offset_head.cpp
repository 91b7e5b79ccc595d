#include "aislib/models/previous_offset_head.h"

namespace aislib::models {

PreviousOffsetHeadImpl::PreviousOffsetHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_offset = register_module("mlp_offset", Mlp(head_mlp_options(options)));
}

ModelOutput PreviousOffsetHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  out.p_interp = batch.p_prev;
  out.p_synth = mlp_offset->forward(h);
  out.p_pred = out.p_interp + out.p_synth;
  return out;
}

}  // namespace aislib::models

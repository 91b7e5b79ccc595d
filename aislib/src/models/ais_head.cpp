#include "aislib/models/ais_head.h"

#include "aislib/models/threaded_gemm.h"

namespace aislib::models {

AisHeadImpl::AisHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_alpha = register_module("mlp_alpha", Mlp(head_mlp_options(options)));
  mlp_synth = register_module("mlp_synth", Mlp(head_mlp_options(options)));
  mlp_beta = register_module("mlp_beta", Mlp(head_mlp_options(options)));
}

ModelOutput AisHeadImpl::forward(const torch::Tensor& h, const rig::MaskedBatch& batch) {
  ModelOutput out;
  torch::Tensor a, s, b;
  if (mlp_alpha->num_layers() >= 2) {
    // The three MLPs read the same h: their first layers are one GEMM (weights concatenated
    // on the fly, so the parameters and checkpoints stay the three MLPs').
    auto la = mlp_alpha->layer(0), ls = mlp_synth->layer(0), lb = mlp_beta->layer(0);
    const int64_t w = la->weight.size(0);
    auto y = mlp_alpha->activate(linear(h, torch::cat({la->weight, ls->weight, lb->weight}),
                                        torch::cat({la->bias, ls->bias, lb->bias})));
    a = mlp_alpha->forward_tail(y.narrow(-1, 0, w));
    s = mlp_synth->forward_tail(y.narrow(-1, w, w));
    b = mlp_beta->forward_tail(y.narrow(-1, 2 * w, w));
  } else {
    a = mlp_alpha->forward(h);
    s = mlp_synth->forward(h);
    b = mlp_beta->forward(h);
  }
  out.alpha = torch::sigmoid(a);
  out.p_interp = lerp_keyposes(batch.p_prev, batch.p_next, out.alpha);
  out.p_synth = s;
  out.beta = torch::sigmoid(b);
  out.p_pred = lerp_keyposes(out.p_interp, out.p_synth, out.beta);
  return out;
}

}  // namespace aislib::models

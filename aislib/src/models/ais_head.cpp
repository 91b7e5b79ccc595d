#include "aislib/models/ais_head.h"

#include <ATen/Parallel.h>
#include <torch/autograd.h>

#include "aislib/models/threaded_gemm.h"
#include "vector_math.h"

namespace aislib::models {
namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

constexpr int64_t kGrain = 1 << 14;

// alpha = sigmoid(a), beta = sigmoid(b), p_interp = p_prev + alpha (p_next - p_prev),
// p_pred = p_interp + beta (s - p_interp), per element.
AISLIB_VECTOR_CLONES
void blend_forward(const float* __restrict a, const float* __restrict s, const float* __restrict b,
                   const float* __restrict p_prev, const float* __restrict p_next,
                   float* __restrict alpha, float* __restrict p_interp, float* __restrict beta,
                   float* __restrict p_pred, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    const float al = gate_sigmoid(a[i]), be = gate_sigmoid(b[i]);
    const float pi = p_prev[i] + al * (p_next[i] - p_prev[i]);
    alpha[i] = al;
    beta[i] = be;
    p_interp[i] = pi;
    p_pred[i] = pi + be * (s[i] - pi);
  }
}

// The chain rule of blend_forward. kGeneral: gradients also reach alpha, p_interp and beta, and
// go to p_prev and p_next (else only p_pred's, into a, s and b, as in training).
template <bool kGeneral>
void blend_backward(const float* __restrict alpha, const float* __restrict beta,
                    const float* __restrict s, const float* __restrict p_prev,
                    const float* __restrict p_next, const float* __restrict g_pred,
                    const float* __restrict g_alpha, const float* __restrict g_interp,
                    const float* __restrict g_beta, float* __restrict d_a, float* __restrict d_s,
                    float* __restrict d_b, float* __restrict d_prev, float* __restrict d_next,
                    int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    const float al = alpha[i], be = beta[i];
    const float span = p_next[i] - p_prev[i];
    const float pi = p_prev[i] + al * span;
    const float gp = g_pred[i];
    float gi = gp * (1.0f - be);
    float ga = 0.0f, gb = gp * (s[i] - pi);
    if constexpr (kGeneral) {
      gi += g_interp[i];
      ga += g_alpha[i];
      gb += g_beta[i];
    }
    ga += gi * span;
    d_a[i] = ga * al * (1.0f - al);
    d_s[i] = gp * be;
    d_b[i] = gb * be * (1.0f - be);
    if constexpr (kGeneral) {
      d_prev[i] = gi * (1.0f - al);
      d_next[i] = gi * al;
    }
  }
}
AISLIB_VECTOR_CLONES
void blend_backward_pred(const float* alpha, const float* beta, const float* s, const float* p_prev,
                         const float* p_next, const float* g_pred, float* d_a, float* d_s,
                         float* d_b, int64_t n) {
  blend_backward<false>(alpha, beta, s, p_prev, p_next, g_pred, nullptr, nullptr, nullptr, d_a, d_s,
                        d_b, nullptr, nullptr, n);
}

// The blend as one autograd node with one pass forward and one backward: through torch it is
// about 8 kernels forward and 15 backward over [B, N, D] tensors.
class AisBlend : public torch::autograd::Function<AisBlend> {
 public:
  static variable_list forward(AutogradContext* ctx, const Tensor& a, const Tensor& s,
                               const Tensor& b, const Tensor& p_prev, const Tensor& p_next) {
    auto alpha = torch::empty_like(a), p_interp = torch::empty_like(a);
    auto beta = torch::empty_like(a), p_pred = torch::empty_like(a);
    const float *ad = a.data_ptr<float>(), *sd = s.data_ptr<float>(), *bd = b.data_ptr<float>();
    const float *pp = p_prev.data_ptr<float>(), *pn = p_next.data_ptr<float>();
    float *al = alpha.data_ptr<float>(), *pi = p_interp.data_ptr<float>();
    float *be = beta.data_ptr<float>(), *pr = p_pred.data_ptr<float>();
    at::parallel_for(0, a.numel(), kGrain, [&](int64_t begin, int64_t end) {
      blend_forward(ad + begin, sd + begin, bd + begin, pp + begin, pn + begin, al + begin,
                    pi + begin, be + begin, pr + begin, end - begin);
    });
    ctx->save_for_backward({alpha, beta, s, p_prev, p_next});
    // Outputs without a gradient stay undefined in backward: materialised, they would be three
    // [B, N, D] zero tensors and would send every step down the general path.
    ctx->set_materialize_grads(false);
    return {alpha, p_interp, beta, p_pred};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor &alpha = saved[0], &beta = saved[1], &s = saved[2];
    const Tensor &p_prev = saved[3], &p_next = saved[4];
    const bool other_outputs = grads[0].defined() || grads[1].defined() || grads[2].defined();
    const bool keyposes = ctx->needs_input_grad(3) || ctx->needs_input_grad(4);
    auto or_zeros = [&](const Tensor& g) {
      return g.defined() ? g.contiguous() : torch::zeros_like(alpha);
    };
    const Tensor g_pred = or_zeros(grads[3]);
    auto d_a = torch::empty_like(alpha), d_s = torch::empty_like(alpha);
    auto d_b = torch::empty_like(alpha);
    const float *al = alpha.data_ptr<float>(), *be = beta.data_ptr<float>();
    const float *sd = s.data_ptr<float>(), *pp = p_prev.data_ptr<float>();
    const float *pn = p_next.data_ptr<float>(), *gp = g_pred.data_ptr<float>();
    float *da = d_a.data_ptr<float>(), *ds = d_s.data_ptr<float>(), *db = d_b.data_ptr<float>();
    if (!other_outputs && !keyposes) {
      at::parallel_for(0, alpha.numel(), kGrain, [&](int64_t begin, int64_t end) {
        blend_backward_pred(al + begin, be + begin, sd + begin, pp + begin, pn + begin, gp + begin,
                            da + begin, ds + begin, db + begin, end - begin);
      });
      return {d_a, d_s, d_b, Tensor(), Tensor()};
    }
    // Rare (a loss on alpha, beta or p_interp, or gradients into the keyposes): not specialised.
    const Tensor g_alpha = or_zeros(grads[0]), g_interp = or_zeros(grads[1]);
    const Tensor g_beta = or_zeros(grads[2]);
    auto d_prev = torch::empty_like(alpha), d_next = torch::empty_like(alpha);
    const float *ga = g_alpha.data_ptr<float>(), *gi = g_interp.data_ptr<float>();
    const float* gb = g_beta.data_ptr<float>();
    float *dp = d_prev.data_ptr<float>(), *dn = d_next.data_ptr<float>();
    at::parallel_for(0, alpha.numel(), kGrain, [&](int64_t begin, int64_t end) {
      blend_backward<true>(al + begin, be + begin, sd + begin, pp + begin, pn + begin, gp + begin,
                           ga + begin, gi + begin, gb + begin, da + begin, ds + begin, db + begin,
                           dp + begin, dn + begin, end - begin);
    });
    if (!keyposes) return {d_a, d_s, d_b, Tensor(), Tensor()};
    return {d_a, d_s, d_b, d_prev, d_next};
  }
};

bool blend_fusable(const std::vector<Tensor>& ts) {
  for (const auto& t : ts) {
    if (!t.device().is_cpu() || t.scalar_type() != at::kFloat || !t.is_contiguous() ||
        t.sizes() != ts[0].sizes()) {
      return false;
    }
  }
  return true;
}

}  // namespace

AisHeadImpl::AisHeadImpl(const HeadOptions& options_) : options(options_) {
  mlp_alpha = register_module("mlp_alpha", Mlp(head_mlp_options(options)));
  mlp_synth = register_module("mlp_synth", Mlp(head_mlp_options(options)));
  mlp_beta = register_module("mlp_beta", Mlp(head_mlp_options(options)));
  if (options.spline_gate()) {
    mlp_gamma = register_module("mlp_gamma", Mlp(head_mlp_options(options)));
    zero_last_layer(mlp_gamma);  // gamma = 1: the whole spline at the start
  }
  if (options.interpolation_prior() && options.residual_synthesis()) {
    // alpha = w_t, a zero offset and beta = 0.5: linear interpolation, with the gated offset
    // learning at half strength from the first step.
    zero_last_layer(mlp_alpha);
    zero_last_layer(mlp_synth);
    zero_last_layer(mlp_beta, 0.0);
  } else if (options.interpolation_prior()) {
    // alpha = sigmoid(0 + logit(w_t)) = w_t and beta = sigmoid(-4) at initialisation: linear
    // interpolation between the keyposes, the synthesis path nearly closed.
    zero_last_layer(mlp_alpha);
    zero_last_layer(mlp_beta, -4.0);
  }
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
    // split, not three narrows: its backward is one cat of the three gradients, where each
    // narrow's would zero a [.., 3W] buffer and autograd would add the three up.
    const auto parts = y.split(w, -1);
    a = mlp_alpha->forward_tail(parts[0]);
    s = mlp_synth->forward_tail(parts[1]);
    b = mlp_beta->forward_tail(parts[2]);
  } else {
    a = mlp_alpha->forward(h);
    s = mlp_synth->forward(h);
    b = mlp_beta->forward(h);
  }
  if (options.interpolation_prior()) a = a + interpolation_prior_logits(batch, a.scalar_type());
  torch::Tensor gamma;
  if (mlp_gamma) gamma = 1.0 + mlp_gamma->forward(h);
  if (options.residual_synthesis()) {
    out.alpha = torch::sigmoid(a);
    out.p_interp = interpolation_path(batch, out.alpha, options, gamma);
    out.beta = torch::sigmoid(b);
    out.p_synth = out.p_interp + s;
    out.p_pred = out.p_interp + out.beta * s;  // = lerp(p_interp, p_synth, beta)
    return out;
  }
  out.p_synth = s;
  // The fused blend interpolates linearly; the spline path takes the torch ops.
  if (!options.spline_interpolation() && blend_fusable({a, s, b, batch.p_prev, batch.p_next})) {
    auto blended = AisBlend::apply(a, s, b, batch.p_prev, batch.p_next);
    out.alpha = blended[0];
    out.p_interp = blended[1];
    out.beta = blended[2];
    out.p_pred = blended[3];
    return out;
  }
  out.alpha = torch::sigmoid(a);
  out.p_interp = interpolation_path(batch, out.alpha, options, gamma);
  out.beta = torch::sigmoid(b);
  out.p_pred = lerp_keyposes(out.p_interp, out.p_synth, out.beta);
  return out;
}

}  // namespace aislib::models

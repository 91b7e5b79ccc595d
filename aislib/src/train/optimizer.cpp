#include "aislib/train/optimizer.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <cmath>
#include <type_traits>

#include "aislib/models/model.h"
#include "aislib/train/loss.h"

namespace aislib::train {
namespace {

using torch::Tensor;

template <typename Base>
struct AdamTraits;
template <>
struct AdamTraits<torch::optim::Adam> {
  using Options = torch::optim::AdamOptions;
  using State = torch::optim::AdamParamState;
  static constexpr bool kDecoupledDecay = false;
};
template <>
struct AdamTraits<torch::optim::AdamW> {
  using Options = torch::optim::AdamWOptions;
  using State = torch::optim::AdamWParamState;
  static constexpr bool kDecoupledDecay = true;
};

bool fusable(const Tensor& p) {
  const auto& g = p.grad();
  return p.device().is_cpu() && p.scalar_type() == at::kFloat && p.is_contiguous() &&
         g.layout() == at::kStrided && g.scalar_type() == at::kFloat && g.is_contiguous() &&
         g.sizes() == p.sizes();
}

/// The scalars of one parameter's update, as floats (torch's float kernels convert them too).
struct Update {
  float beta1, one_minus_beta1, beta2, one_minus_beta2, sqrt_bias_correction2, eps, step_size;
  float l2_decay;         ///< Adam: grad + decay * p
  float decoupled_scale;  ///< AdamW: p * (1 - lr * decay), applied first
};

// Per element, torch's sequence: (AdamW: p *= 1 - lr·wd), (Adam: g += wd·p), m = m·β1 + (1-β1)·g,
// v = v·β2 + (1-β2)·g·g, denom = sqrt(v) / sqrt(bc2) + eps, p += -step_size · m / denom.
void update_range(float* p, const float* g, float* m, float* v, int64_t n, const Update& u) {
  for (int64_t i = 0; i < n; ++i) {
    float pi = p[i];
    float gi = g[i];
    pi = pi * u.decoupled_scale;
    gi = gi + u.l2_decay * pi;
    const float mi = m[i] * u.beta1 + u.one_minus_beta1 * gi;
    const float vi = v[i] * u.beta2 + u.one_minus_beta2 * gi * gi;
    const float denom = std::sqrt(vi) / u.sqrt_bias_correction2 + u.eps;
    m[i] = mi;
    v[i] = vi;
    p[i] = pi + -u.step_size * (mi / denom);
  }
}

}  // namespace

template <typename Base>
Tensor FusedAdamT<Base>::step(torch::optim::Optimizer::LossClosure closure) {
  using Traits = AdamTraits<Base>;
  for (auto& group : this->param_groups_) {
    const auto& options = static_cast<const typename Traits::Options&>(group.options());
    for (const auto& p : group.params()) {
      if (p.grad().defined() && (options.amsgrad() || !fusable(p))) return Base::step(closure);
    }
  }
  torch::NoGradGuard no_grad;
  Tensor loss;
  if (closure != nullptr) {
    at::AutoGradMode enable_grad(true);
    loss = closure();
  }
  for (auto& group : this->param_groups_) {
    const auto& options = static_cast<const typename Traits::Options&>(group.options());
    for (auto& p : group.params()) {
      if (!p.grad().defined()) continue;
      const std::string key = c10::guts::to_string(p.unsafeGetTensorImpl());
      auto found = this->state_.find(key);
      if (found == this->state_.end()) {
        auto state = std::make_unique<typename Traits::State>();
        state->step(0);
        state->exp_avg(torch::zeros_like(p, at::MemoryFormat::Contiguous));
        state->exp_avg_sq(torch::zeros_like(p, at::MemoryFormat::Contiguous));
        found = this->state_.emplace(key, std::move(state)).first;
      }
      auto& state = static_cast<typename Traits::State&>(*found->second);
      // A loaded state may not be contiguous; the fused pass needs it to be.
      if (!state.exp_avg().is_contiguous()) state.exp_avg(state.exp_avg().contiguous());
      if (!state.exp_avg_sq().is_contiguous()) state.exp_avg_sq(state.exp_avg_sq().contiguous());
      state.step(state.step() + 1);
      const double beta1 = std::get<0>(options.betas()), beta2 = std::get<1>(options.betas());
      const double bias_correction1 = 1 - std::pow(beta1, state.step());
      const double bias_correction2 = 1 - std::pow(beta2, state.step());
      const double decay = options.weight_decay();
      Update u{};
      u.beta1 = static_cast<float>(beta1);
      u.one_minus_beta1 = static_cast<float>(1 - beta1);
      u.beta2 = static_cast<float>(beta2);
      u.one_minus_beta2 = static_cast<float>(1 - beta2);
      u.sqrt_bias_correction2 = static_cast<float>(std::sqrt(bias_correction2));
      u.eps = static_cast<float>(options.eps());
      u.step_size = static_cast<float>(options.lr() / bias_correction1);
      u.l2_decay = Traits::kDecoupledDecay ? 0.0f : static_cast<float>(decay);
      u.decoupled_scale =
          Traits::kDecoupledDecay ? static_cast<float>(1 - options.lr() * decay) : 1.0f;
      float* pd = p.template data_ptr<float>();
      const float* gd = p.grad().template data_ptr<float>();
      float* md = state.exp_avg().template data_ptr<float>();
      float* vd = state.exp_avg_sq().template data_ptr<float>();
      at::parallel_for(0, p.numel(), 1 << 15, [&](int64_t begin, int64_t end) {
        update_range(pd + begin, gd + begin, md + begin, vd + begin, end - begin, u);
      });
    }
  }
  return loss;
}

template class FusedAdamT<torch::optim::Adam>;
template class FusedAdamT<torch::optim::AdamW>;

std::unique_ptr<torch::optim::Optimizer> make_optimizer(const OptimConfig& o,
                                                        models::ModelImpl& model,
                                                        PoseLossImpl& loss) {
  // sigma_d gets no weight decay: decay would pull it to 0 and blow up 1 / (2 sigma^2).
  std::vector<Tensor> weights = model.parameters();
  std::vector<Tensor> sigmas = loss.sigma_parameters();
  auto build = [&](auto base, auto* tag) -> std::unique_ptr<torch::optim::Optimizer> {
    using Options = decltype(base);
    using Optimizer = std::remove_pointer_t<decltype(tag)>;
    std::vector<torch::optim::OptimizerParamGroup> groups;
    groups.emplace_back(weights, std::make_unique<Options>(base));
    if (!sigmas.empty()) {
      groups.emplace_back(sigmas, std::make_unique<Options>(Options(base).weight_decay(0)));
    }
    return std::make_unique<Optimizer>(std::move(groups), base);
  };
  if (o.optimizer == "adamw") {
    return build(
        torch::optim::AdamWOptions(o.lr).betas({o.beta1, o.beta2}).weight_decay(o.weight_decay),
        static_cast<FusedAdamW*>(nullptr));
  }
  return build(
      torch::optim::AdamOptions(o.lr).betas({o.beta1, o.beta2}).weight_decay(o.weight_decay),
      static_cast<FusedAdam*>(nullptr));
}

void clear_gradients(torch::optim::Optimizer& optimizer) {
  for (auto& group : optimizer.param_groups()) {
    for (auto& p : group.params()) p.mutable_grad().reset();
  }
}

}  // namespace aislib::train

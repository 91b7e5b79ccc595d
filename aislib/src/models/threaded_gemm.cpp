#include "aislib/models/threaded_gemm.h"

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/nn/functional/linear.h>

#include <algorithm>

namespace aislib::models {
namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Below this many multiply-adds a split costs more than it saves.
constexpr double kMinSplitMacs = 4.0e6;
constexpr int64_t kRowAlign = 16;

bool worth_splitting(const Tensor& a, const Tensor& b) {
  if (at::get_num_threads() < 2 || at::in_parallel_region()) return false;
  if (!a.device().is_cpu() || a.scalar_type() != at::kFloat || b.scalar_type() != at::kFloat) {
    return false;
  }
  const double macs = static_cast<double>(a.size(0)) * a.size(1) * b.size(1);
  return a.size(0) >= 2 * kRowAlign && macs >= kMinSplitMacs;
}

}  // namespace

void threaded_mm_out(Tensor& out, const Tensor& a, const Tensor& b, const Tensor& bias) {
  if (!worth_splitting(a, b)) {
    if (bias.defined()) {
      at::addmm_out(out, bias, a, b);
    } else {
      at::mm_out(out, a, b);
    }
    return;
  }
  const int64_t m = a.size(0), threads = at::get_num_threads();
  const int64_t chunk = (m + threads - 1) / threads;
  const int64_t rows = (chunk + kRowAlign - 1) / kRowAlign * kRowAlign;
  at::parallel_for(0, m, rows, [&](int64_t begin, int64_t end) {
    // Grad mode is per thread, and OpenMP's workers do not inherit the caller's: these out=
    // products are never differentiated (linear's backward is written out below).
    torch::NoGradGuard no_grad;
    // Rows of a contiguous output are contiguous, so BLAS writes them in place.
    auto o = out.narrow(0, begin, end - begin);
    if (bias.defined()) {
      at::addmm_out(o, bias, a.narrow(0, begin, end - begin), b);
    } else {
      at::mm_out(o, a.narrow(0, begin, end - begin), b);
    }
  });
}

Tensor threaded_mm(const Tensor& a, const Tensor& b, const Tensor& bias) {
  auto out = torch::empty({a.size(0), b.size(1)}, a.options());
  threaded_mm_out(out, a, b, bias);
  return out;
}

namespace {

class ThreadedLinear : public torch::autograd::Function<ThreadedLinear> {
 public:
  // No bias: an empty tensor (autograd functions take no undefined inputs).
  static variable_list forward(AutogradContext* ctx, Tensor x, Tensor weight, Tensor bias) {
    auto x2 = x.reshape({-1, x.size(-1)});
    ctx->save_for_backward({x2, weight});
    const bool has_bias = bias.numel() > 0;
    ctx->saved_data["has_bias"] = has_bias;
    if (!has_bias) bias = Tensor();
    auto shape = x.sizes().vec();
    shape.back() = weight.size(0);
    return {threaded_mm(x2, weight.t(), bias).view(shape)};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    auto saved = ctx->get_saved_variables();
    const auto &x2 = saved[0], &weight = saved[1];
    auto dy = grad_outputs[0].reshape({-1, weight.size(0)});
    Tensor dx, dw, db;
    if (ctx->needs_input_grad(0)) {
      auto shape = grad_outputs[0].sizes().vec();
      shape.back() = weight.size(1);
      dx = threaded_mm(dy, weight).view(shape);
    }
    if (ctx->needs_input_grad(1)) dw = threaded_mm(dy.t(), x2);  // split over output features
    if (ctx->saved_data["has_bias"].toBool() && ctx->needs_input_grad(2)) db = dy.sum(0);
    return {dx, dw, db};
  }
};

}  // namespace

Tensor linear(const Tensor& x, const Tensor& weight, const Tensor& bias) {
  if (!x.device().is_cpu() || x.scalar_type() != at::kFloat || at::get_num_threads() < 2) {
    return torch::nn::functional::linear(x, weight, bias);
  }
  return ThreadedLinear::apply(x, weight,
                               bias.defined() ? bias : torch::empty({0}, x.options()))[0];
}

}  // namespace aislib::models

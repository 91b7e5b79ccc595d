#include "aislib/models/threaded_gemm.h"

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/nn/functional/linear.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "aislib/models/precision.h"
#include "bf16_panels.h"

// oneDNN's C API GEMM (libdnnl.so.2, which libtorch itself links; Debian ships no headers).
// Row-major; returns dnnl_status_t, 0 = success.
extern "C" int dnnl_gemm_bf16bf16f32(char transa, char transb, int64_t m, int64_t n, int64_t k,
                                     float alpha, const uint16_t* a, int64_t lda, const uint16_t* b,
                                     int64_t ldb, float beta, float* c, int64_t ldc);

namespace aislib::models {

// VCVTNE2PS2BF16 where the CPU has it (32 floats per instruction; a step rounds every bf16 GEMM
// operand, the recurrence's included), then the integer rounding for the rest: the same bits.
void round_to_bf16(const float* x, uint16_t* out, int64_t n) {
  for (int64_t i = round_to_bf16_native(x, out, n); i < n; ++i) out[i] = round_one_to_bf16(x[i]);
}

void gemm_bf16(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, float alpha,
               const uint16_t* a, int64_t lda, const uint16_t* b, int64_t ldb, float beta, float* c,
               int64_t ldc) {
  const int status = dnnl_gemm_bf16bf16f32(trans_a ? 'T' : 'N', trans_b ? 'T' : 'N', m, n, k, alpha,
                                           a, lda, b, ldb, beta, c, ldc);
  if (status != 0) {
    throw std::runtime_error("oneDNN bf16 GEMM failed (dnnl_status_t " + std::to_string(status) +
                             ") for [" + std::to_string(m) + ", " + std::to_string(k) + "] x [" +
                             std::to_string(k) + ", " + std::to_string(n) + "]");
  }
}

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

// A bf16 copy of a float matrix as a GEMM operand: its data, whether it is stored transposed,
// and its leading dimension. Row-major and transposed views keep their layout (no copy of x).
// The copy goes into a per-thread buffer that the next conversion in the same slot reuses: one
// GEMM reads two operands (slots 0 and 1) before the thread converts again. torch's
// x.to(kBFloat16) allocated a tensor and dispatched an op for each of the 56 operands of a
// quick-scale step (0.8 of its 5.9 ms of ops, docs/performance.md).
struct Bf16Operand {
  const uint16_t* data = nullptr;
  bool trans = false;
  int64_t ld = 0;
};

uint16_t* bf16_buffer(int slot, int64_t size) {
  thread_local std::vector<uint16_t> buffers[2];
  auto& buffer = buffers[slot];
  if (static_cast<int64_t>(buffer.size()) < size) buffer.resize(static_cast<size_t>(size));
  return buffer.data();
}

// lines x width floats, line i starting at src + i * stride, packed into dst.
void round_lines(const float* src, int64_t lines, int64_t width, int64_t stride, uint16_t* dst) {
  if (stride == width) return round_to_bf16(src, dst, lines * width);
  for (int64_t i = 0; i < lines; ++i) round_to_bf16(src + i * stride, dst + i * width, width);
}

Bf16Operand bf16_operand(const Tensor& x, int slot) {
  const int64_t rows = x.size(0), cols = x.size(1);
  uint16_t* dst = bf16_buffer(slot, std::max<int64_t>(1, rows * cols));
  if (x.stride(1) == 1 && x.stride(0) >= std::max<int64_t>(1, cols)) {
    round_lines(x.data_ptr<float>(), rows, cols, x.stride(0), dst);
    return {dst, false, std::max<int64_t>(1, cols)};
  }
  if (x.stride(0) == 1 && x.stride(1) >= std::max<int64_t>(1, rows)) {
    round_lines(x.data_ptr<float>(), cols, rows, x.stride(1), dst);
    return {dst, true, std::max<int64_t>(1, rows)};
  }
  const Tensor dense = x.contiguous();
  round_to_bf16(dense.data_ptr<float>(), dst, rows * cols);
  return {dst, false, std::max<int64_t>(1, cols)};
}

bool takes_bf16(const Tensor& a, const Tensor& b) {
  return gemm_precision() == Precision::kBf16 && a.device().is_cpu() &&
         a.scalar_type() == at::kFloat && b.scalar_type() == at::kFloat;
}

}  // namespace

void bf16_mm_out(Tensor& out, const Tensor& a, const Tensor& b, const Tensor& bias) {
  const int64_t m = a.size(0), k = a.size(1), n = b.size(1);
  if (out.stride(1) != 1 || out.stride(0) < n) {
    auto tmp = torch::empty({m, n}, out.options());
    bf16_mm_out(tmp, a, b, bias);
    out.copy_(tmp);
    return;
  }
  float beta = 0.0f;
  if (bias.defined()) {
    out.copy_(bias.expand({m, n}));
    beta = 1.0f;
  }
  if (m == 0 || n == 0) return;
  if (k == 0) {
    if (!bias.defined()) out.zero_();
    return;
  }
  const auto oa = bf16_operand(a, 0), ob = bf16_operand(b, 1);
  gemm_bf16(oa.trans, ob.trans, m, n, k, 1.0f, oa.data, oa.ld, ob.data, ob.ld, beta,
            out.data_ptr<float>(), out.stride(0));
}

void threaded_mm_out(Tensor& out, const Tensor& a, const Tensor& b, const Tensor& bias) {
  if (takes_bf16(a, b)) return bf16_mm_out(out, a, b, bias);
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
  static variable_list forward(AutogradContext* ctx, const Tensor& x, const Tensor& weight,
                               Tensor bias) {
    ctx->saved_data["bf16"] = gemm_precision() == Precision::kBf16;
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
    const PrecisionGuard precision(ctx->saved_data["bf16"].toBool() ? Precision::kBf16
                                                                    : Precision::kFp32);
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
  if (!x.device().is_cpu() || x.scalar_type() != at::kFloat ||
      (at::get_num_threads() < 2 && gemm_precision() == Precision::kFp32)) {
    return torch::nn::functional::linear(x, weight, bias);
  }
  return ThreadedLinear::apply(x, weight,
                               bias.defined() ? bias : torch::empty({0}, x.options()))[0];
}

}  // namespace aislib::models

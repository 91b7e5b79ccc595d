#include "aislib/models/bilstm_encoder.h"

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/nn/functional/dropout.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "aislib/models/precision.h"
#include "aislib/models/threaded_gemm.h"
#include "bf16_panels.h"
#include "vector_math.h"

namespace aislib::models {
namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// [B, N] gather index that reverses every sequence within its length (padding stays).
Tensor reversal_index(int64_t n, const Tensor& lengths, const torch::Device& device) {
  auto t = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(device)).unsqueeze(0);
  auto len = lengths.to(torch::kLong).to(device).unsqueeze(1);
  return torch::where(t < len, len - 1 - t, t);
}

// x [B, N, F] with frames permuted by index [B, N] (the reversal is its own inverse).
Tensor permute_frames(const Tensor& x, const Tensor& index) {
  return x.gather(1, index.unsqueeze(2).expand_as(x));
}

// The recurrent GEMMs go straight to the BLAS that torch itself uses (libblas.so.3): per step
// they are tiny, and through torch each would pay dispatch, views and, at batch 1, OpenBLAS's
// packing of the whole W_hh (an M = 1 sgemm packs 1 MiB to multiply it by one vector; sgemv
// reads it in place).
extern "C" {
void sgemv_(const char* trans, const int* m, const int* n, const float* alpha, const float* a,
            const int* lda, const float* x, const int* incx, const float* beta, float* y,
            const int* incy);
void sgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k,
            const float* alpha, const float* a, const int* lda, const float* b, const int* ldb,
            const float* beta, float* c, const int* ldc);
}

// Register-blocked kernels for the recurrent products at batch >= 2 with H a multiple of 8. The
// per-step product is small ([B, H] x [H, 4H] forward, [B, 4H] x [4H, H] backward), and OpenBLAS
// packs all of W_hh (1 MiB) into its own layout on every call. Here W_hh is packed once per pass
// into column panels, and each step streams them: no horizontal sums, and each panel is read once
// per block of batch rows, from cache. GCC vector extensions: an AVX-512 build where the CPU has
// it, else AVX2 registers in the x86-64-v3 clone and pairs of SSE registers in the default one.
using Vec8 = float __attribute__((vector_size(32)));
// Passing Vec8 by value is an ABI question only across translation units; these are internal.
#pragma GCC diagnostic ignored "-Wpsabi"

constexpr int64_t kPanelWidth = 16;

inline Vec8 load8(const float* p) {
  Vec8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Column panels of M [rows, cols], M(r, c) = m[r * row_stride + c * col_stride], cols a multiple
// of 8: panel p holds columns [16p, 16p + 16) of every row, row by row (the last panel may be 8
// wide), and starts at 16p * rows.
std::vector<float> pack_panels(const float* m, int64_t rows, int64_t cols, int64_t row_stride,
                               int64_t col_stride) {
  std::vector<float> panels(static_cast<size_t>(rows * cols));
  for (int64_t c0 = 0; c0 < cols; c0 += kPanelWidth) {
    const int64_t width = std::min(kPanelWidth, cols - c0);
    float* panel = panels.data() + c0 * rows;
    for (int64_t r = 0; r < rows; ++r) {
      for (int64_t c = 0; c < width; ++c) {
        panel[r * width + c] = m[r * row_stride + (c0 + c) * col_stride];
      }
    }
  }
  return panels;
}

// out[b, c] (+)= sum_r x[b, r] M(r, c) for kRows batch rows and the kVecs * 8 columns of one panel.
// Always inlined, so that it is compiled for the caller's clone and its accumulators stay in
// registers.
template <int kRows, int kVecs>
[[gnu::always_inline]] inline void panel_block(const float* panel, const float* x, int64_t depth,
                                               float* out, int64_t out_stride, bool accumulate) {
  constexpr int64_t kLanes = 8;
  Vec8 acc[kRows][kVecs];
  for (int64_t r = 0; r < kRows; ++r) {
    for (int64_t v = 0; v < kVecs; ++v) {
      acc[r][v] = accumulate ? load8(out + r * out_stride + kLanes * v) : Vec8{};
    }
  }
  for (int64_t i = 0; i < depth; ++i) {
    Vec8 m[kVecs];
    for (int64_t v = 0; v < kVecs; ++v) m[v] = load8(panel + (i * kVecs + v) * kLanes);
    for (int64_t r = 0; r < kRows; ++r) {
      const float s = x[r * depth + i];
      for (int64_t v = 0; v < kVecs; ++v) acc[r][v] += s * m[v];
    }
  }
  for (int64_t r = 0; r < kRows; ++r) {
    for (int64_t v = 0; v < kVecs; ++v) {
      std::memcpy(out + r * out_stride + kLanes * v, &acc[r][v], sizeof(Vec8));
    }
  }
}

// panel_block for a full panel (16 columns) or the 8-wide last one.
template <int kRows>
[[gnu::always_inline]] inline void panel_rows(bool full, const float* panel, const float* x,
                                              int64_t depth, float* out, int64_t out_stride,
                                              bool accumulate) {
  if (full) {
    panel_block<kRows, 2>(panel, x, depth, out, out_stride, accumulate);
  } else {
    panel_block<kRows, 1>(panel, x, depth, out, out_stride, accumulate);
  }
}

// out[B, cols] (+)= x[B, depth] M, with M packed by pack_panels(rows = depth), in blocks of
// kBlock batch rows (then 4, then 1).
template <int kBlock>
[[gnu::always_inline]] inline void panel_gemm_blocked(const float* panels, const float* x,
                                                      float* out, int64_t batch, int64_t depth,
                                                      int64_t cols, bool accumulate) {
  for (int64_t c0 = 0; c0 < cols; c0 += kPanelWidth) {
    const float* panel = panels + c0 * depth;
    const bool full = c0 + kPanelWidth <= cols;
    int64_t b = 0;
    for (; b + kBlock <= batch; b += kBlock) {
      panel_rows<kBlock>(full, panel, x + b * depth, depth, out + b * cols + c0, cols, accumulate);
    }
    if constexpr (kBlock > 4) {
      for (; b + 4 <= batch; b += 4) {
        panel_rows<4>(full, panel, x + b * depth, depth, out + b * cols + c0, cols, accumulate);
      }
    }
    for (; b < batch; ++b) {
      panel_rows<1>(full, panel, x + b * depth, depth, out + b * cols + c0, cols, accumulate);
    }
  }
}

// 4 batch rows by 16 columns: 8 accumulators, which 16 AVX2 registers hold.
AISLIB_VECTOR_CLONES
void panel_gemm_avx2(const float* panels, const float* x, float* out, int64_t batch, int64_t depth,
                     int64_t cols, bool accumulate) {
  panel_gemm_blocked<4>(panels, x, out, batch, depth, cols, accumulate);
}

// With AVX-512's 32 registers, 8 batch rows by 16 columns: each panel row loaded feeds 16 FMAs
// instead of 8 (measured alone, B = 16, H = 256: forward 91-95 -> 98-106 GFLOP/s, backward
// 97-101 -> 106-111 per core).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__)
#define AISLIB_AVX512_PANELS 1
__attribute__((target("arch=x86-64-v4"))) void panel_gemm_avx512(const float* panels,
                                                                 const float* x, float* out,
                                                                 int64_t batch, int64_t depth,
                                                                 int64_t cols, bool accumulate) {
  panel_gemm_blocked<8>(panels, x, out, batch, depth, cols, accumulate);
}
#endif

void panel_gemm(const float* panels, const float* x, float* out, int64_t batch, int64_t depth,
                int64_t cols, bool accumulate) {
#ifdef AISLIB_AVX512_PANELS
  static const bool avx512 = __builtin_cpu_supports("x86-64-v4") != 0;
  if (avx512) return panel_gemm_avx512(panels, x, out, batch, depth, cols, accumulate);
#endif
  panel_gemm_avx2(panels, x, out, batch, depth, cols, accumulate);
}

// Whether the recurrent products take the panel kernels (else BLAS on W_hh itself).
bool use_panels(int64_t batch, int64_t hidden) { return batch >= 2 && hidden % 8 == 0; }

// One direction's W_hh [4H, H] (torch's weight_hh, row-major) as the step products read it: fp32
// as is plus its column panels for the forward product (M = W_hh^T [H, 4H]) or the backward one
// (M = W_hh) where those take the panel kernels; or, in bf16, a bf16 copy of W_hh and a bf16
// buffer for the step's left operand (h_{t-1} forward, the gate grads backward).
//
// bf16 takes the bf16 panel kernels (bf16_panels.h: W_hh rounded and packed once per pass) where
// they run and H is a multiple of 16, else oneDNN's GEMM, one general call per step.
// (Before the panel kernels, a rule that kept the recurrent products fp32 below 96 units was
// measured and dropped: at H = 64 with two processes side by side, as --jobs 2 runs the small
// scales, oneDNN's bf16 products were still the faster.)
class RecurrentWeights {
 public:
  RecurrentWeights(const float* w, int64_t batch, int64_t hidden, bool backward, bool bf16)
      : w_(w), batch_(batch), hidden_(hidden) {
    if (bf16) {
      operand_.resize(static_cast<size_t>(batch * 4 * hidden));
      if (batch >= 2 && bf16_panels_fit(hidden, 4 * hidden) && bf16_panels_available()) {
        bf16_panels_ = backward ? pack_bf16_panels(w, 4 * hidden, hidden, hidden, 1)
                                : pack_bf16_panels(w, hidden, 4 * hidden, 1, hidden);
        return;
      }
      w_bf16_.resize(static_cast<size_t>(4 * hidden * hidden));
      round_to_bf16(w, w_bf16_.data(), 4 * hidden * hidden);
    } else if (use_panels(batch, hidden)) {
      panels_ = backward ? pack_panels(w, 4 * hidden, hidden, hidden, 1)
                         : pack_panels(w, hidden, 4 * hidden, 1, hidden);
    }
  }

  // out[B, 4H] += h[B, H] W^T.
  void forward(const float* h, float* out) {
    const int64_t hidden = hidden_, batch = batch_;
    if (!operand_.empty()) {  // bf16
      round_to_bf16(h, operand_.data(), batch * hidden);
      if (!bf16_panels_.empty()) {
        return panel_gemm_bf16(bf16_panels_.data(), operand_.data(), out, batch, hidden, 4 * hidden,
                               /*accumulate=*/true);
      }
      return gemm_bf16(false, true, batch, 4 * hidden, hidden, 1.0f, operand_.data(), hidden,
                       w_bf16_.data(), hidden, 1.0f, out, 4 * hidden);
    }
    if (!panels_.empty()) {
      return panel_gemm(panels_.data(), h, out, batch, hidden, 4 * hidden, /*accumulate=*/true);
    }
    const int b = static_cast<int>(batch), k = static_cast<int>(hidden), m = 4 * k, one = 1;
    const float alpha = 1.0f, beta = 1.0f;
    if (b == 1) {
      sgemv_("T", &k, &m, &alpha, w_, &k, h, &one, &beta, out, &one);
    } else {
      sgemm_("T", "N", &m, &b, &k, &alpha, w_, &k, h, &k, &beta, out, &m);
    }
  }

  // out[B, H] = g[B, 4H] W: the recurrent part of dh_{t-1}.
  void backward(const float* g, float* out) {
    const int64_t hidden = hidden_, batch = batch_;
    if (!operand_.empty()) {  // bf16
      round_to_bf16(g, operand_.data(), batch * 4 * hidden);
      if (!bf16_panels_.empty()) {
        return panel_gemm_bf16(bf16_panels_.data(), operand_.data(), out, batch, 4 * hidden, hidden,
                               /*accumulate=*/false);
      }
      return gemm_bf16(false, false, batch, hidden, 4 * hidden, 1.0f, operand_.data(), 4 * hidden,
                       w_bf16_.data(), hidden, 0.0f, out, hidden);
    }
    if (!panels_.empty()) {
      return panel_gemm(panels_.data(), g, out, batch, 4 * hidden, hidden, /*accumulate=*/false);
    }
    const int b = static_cast<int>(batch), k = static_cast<int>(hidden), m = 4 * k, one = 1;
    const float alpha = 1.0f, beta = 0.0f;
    if (b == 1) {
      sgemv_("N", &k, &m, &alpha, w_, &k, g, &one, &beta, out, &one);
    } else {
      sgemm_("N", "N", &k, &b, &m, &alpha, w_, &k, g, &m, &beta, out, &k);
    }
  }

 private:
  const float* w_;
  int64_t batch_, hidden_;
  std::vector<float> panels_;
  std::vector<uint16_t> w_bf16_, bf16_panels_, operand_;
};

// The elementwise part of one step for one batch row (torch's LSTM cell, gate order i, f, g, o):
//   i, f, o = sigmoid, g = tanh;  c_t = f c_{t-1} + i g;  h_t = o tanh(c_t).
// The gates hold the pre-activations (P_t + h_{t-1} W_hh^T) and get the activated gates (kept for
// backward). Restrict parameters of an inlined function: that is what lets GCC vectorise it.
inline void cell_activations_row(float* __restrict gi, float* __restrict gf, float* __restrict gg,
                                 float* __restrict go, const float* __restrict c_prev,
                                 float* __restrict c, float* __restrict tanh_c, float* __restrict h,
                                 int64_t hidden) {
  for (int64_t j = 0; j < hidden; ++j) {
    const float i = gate_sigmoid(gi[j]), f = gate_sigmoid(gf[j]);
    const float g = gate_tanh(gg[j]), o = gate_sigmoid(go[j]);
    const float ct = f * c_prev[j] + i * g;
    const float tc = gate_tanh(ct);
    gi[j] = i;
    gf[j] = f;
    gg[j] = g;
    go[j] = o;
    c[j] = ct;
    tanh_c[j] = tc;
    h[j] = o * tc;
  }
}

// gates [B, 4H]; c_prev, c, tanh_c, h [B, H].
AISLIB_VECTOR_CLONES
void cell_activations(float* gates, const float* c_prev, float* c, float* tanh_c, float* h,
                      int64_t batch, int64_t hidden) {
  for (int64_t b = 0; b < batch; ++b) {
    float* g = gates + b * 4 * hidden;
    const int64_t s = b * hidden;
    cell_activations_row(g, g + hidden, g + 2 * hidden, g + 3 * hidden, c_prev + s, c + s,
                         tanh_c + s, h + s, hidden);
  }
}

// The BPTT of one step (elementwise part) for one batch row: from dh (output grad + recurrent
// grad) and dc, the pre-activation gate grads and dc_{t-1} (in place of dc).
inline void cell_backward_row(const float* __restrict gi, const float* __restrict gf,
                              const float* __restrict gg, const float* __restrict go,
                              const float* __restrict tanh_c, const float* __restrict c_prev,
                              const float* __restrict dh_out, const float* __restrict dh_rec,
                              float* __restrict dc, float* __restrict dgi, float* __restrict dgf,
                              float* __restrict dgg, float* __restrict dgo, int64_t hidden) {
  for (int64_t j = 0; j < hidden; ++j) {
    const float i = gi[j], f = gf[j], g = gg[j], o = go[j];
    const float dh = dh_out[j] + dh_rec[j];
    const float t = tanh_c[j];
    const float dct = dc[j] + dh * o * (1.0f - t * t);
    dgi[j] = dct * g * i * (1.0f - i);
    dgf[j] = dct * c_prev[j] * f * (1.0f - f);
    dgg[j] = dct * i * (1.0f - g * g);
    dgo[j] = dh * t * o * (1.0f - o);
    dc[j] = dct * f;
  }
}

// gates, dgates [B, 4H]; the rest [B, H].
AISLIB_VECTOR_CLONES
void cell_backward(const float* gates, const float* tanh_c, const float* c_prev,
                   const float* dh_out, const float* dh_rec, float* dc, float* dgates,
                   int64_t batch, int64_t hidden) {
  for (int64_t b = 0; b < batch; ++b) {
    const float* g = gates + b * 4 * hidden;
    float* dg = dgates + b * 4 * hidden;
    const int64_t s = b * hidden;
    cell_backward_row(g, g + hidden, g + 2 * hidden, g + 3 * hidden, tanh_c + s, c_prev + s,
                      dh_out + s, dh_rec + s, dc + s, dg, dg + hidden, dg + 2 * hidden,
                      dg + 3 * hidden, hidden);
  }
}

// Runs fn(d) for both directions: on two threads when torch has them (each direction keeps its
// recurrent weights in its own core's cache), else one after the other.
template <typename F>
void for_both_directions(F&& fn) {
  if (at::get_num_threads() >= 2 && !at::in_parallel_region()) {
    at::parallel_for(0, 2, 1, [&](int64_t begin, int64_t end) {
      torch::NoGradGuard no_grad;  // per thread: OpenMP's workers do not inherit the caller's
      for (int64_t d = begin; d < end; ++d) fn(d);
    });
  } else {
    fn(0);
    fn(1);
  }
}

// The layer's frame orders. Direction 0 reads frame t at step t and direction 1 frame index[b, t]
// (the reversal within each length, its own inverse); both keep time-major [N, B, ...] rows, so
// each direction's frames are one matrix. Each conversion below is one threaded pass, where
// torch's transpose, gather and cat took two or three.
constexpr int64_t kCopyFloats = 1 << 15;  // per chunk of rows: below this, one thread copies

// Runs fn(row) for rows [0, rows) of `width` floats each, in chunks over torch's threads.
template <typename F>
void for_rows(int64_t rows, int64_t width, F&& fn) {
  const int64_t grain = std::max<int64_t>(1, kCopyFloats / std::max<int64_t>(1, width));
  at::parallel_for(0, rows, grain, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) fn(r);
  });
}

// v [B, N, C] -> [2, N, B, W]: direction 0 gets columns [0, W) of frame t at step t, direction
// 1 columns [second, second + W) of frame index[b, t]. For the layer's input x (W = C = I,
// second = 0) and for its output's gradient (W = H, second = H).
Tensor to_direction_order(const Tensor& v, int64_t width, int64_t second, const int64_t* index) {
  const int64_t B = v.size(0), N = v.size(1), C = v.size(2);
  const auto vc = v.contiguous();
  auto out = torch::empty({2, N, B, width}, v.options());
  const float* src = vc.data_ptr<float>();
  float* dst = out.data_ptr<float>();
  const auto bytes = static_cast<size_t>(width) * sizeof(float);
  for_rows(N * B, 2 * width, [&](int64_t r) {
    const int64_t t = r / B, b = r % B;
    std::memcpy(dst + r * width, src + (b * N + t) * C, bytes);
    std::memcpy(dst + (N * B + r) * width, src + (b * N + index[b * N + t]) * C + second, bytes);
  });
  return out;
}

// Both directions' states h [2, N + 1, B, H] (h[:, 0] = h_{-1}) -> the layer's output
// y [B, N, 2H] in input frame order, forward direction first.
Tensor states_to_output(const Tensor& h, const int64_t* index) {
  const int64_t N = h.size(1) - 1, B = h.size(2), H = h.size(3);
  auto y = torch::empty({B, N, 2 * H}, h.options());
  const float* src = h.data_ptr<float>();
  float* dst = y.data_ptr<float>();
  const auto bytes = static_cast<size_t>(H) * sizeof(float);
  const int64_t direction = (N + 1) * B * H;
  for_rows(B * N, 2 * H, [&](int64_t r) {
    const int64_t b = r / N, t = r % N;
    std::memcpy(dst + r * 2 * H, src + ((t + 1) * B + b) * H, bytes);
    std::memcpy(dst + r * 2 * H + H, src + direction + ((index[r] + 1) * B + b) * H, bytes);
  });
  return y;
}

// dx [B, N, I] from the two directions' input gradients dx_f, dx_b [N, B, I] (step order).
Tensor input_grad_from_directions(const Tensor& dx_f, const Tensor& dx_b, const int64_t* index) {
  const int64_t N = dx_f.size(0), B = dx_f.size(1), I = dx_f.size(2);
  auto dx = torch::empty({B, N, I}, dx_f.options());
  const float* f = dx_f.data_ptr<float>();
  const float* r_b = dx_b.data_ptr<float>();
  float* dst = dx.data_ptr<float>();
  for_rows(B * N, 3 * I, [&](int64_t r) {
    const int64_t b = r / N, t = r % N;
    const float* __restrict a = f + (t * B + b) * I;
    const float* __restrict c = r_b + (index[r] * B + b) * I;
    float* __restrict o = dst + r * I;
    for (int64_t i = 0; i < I; ++i) o[i] = a[i] + c[i];
  });
  return dx;
}

/// One bidirectional layer with a hand-written backward pass: both directions' input projections
/// for all frames in one GEMM, the two recurrences side by side, and the weight gradients as one
/// GEMM per weight over all frames. Numerically torch's LSTM cell, step for step.
class BiLstmLayerFunction : public torch::autograd::Function<BiLstmLayerFunction> {
 public:
  // x [B, N, I]; index [B, N] (reversal); per direction: w_ih [4H, I], w_hh [4H, H], b_ih, b_hh.
  static variable_list forward(AutogradContext* ctx, const Tensor& x, const Tensor& index,
                               const Tensor& w_ih_f, const Tensor& w_hh_f, const Tensor& b_ih_f,
                               const Tensor& b_hh_f, const Tensor& w_ih_b, const Tensor& w_hh_b,
                               const Tensor& b_ih_b, const Tensor& b_hh_b) {
    const int64_t B = x.size(0), N = x.size(1), I = x.size(2), H = w_hh_f.size(1);
    // The precision is the caller thread's (the direction threads below do not inherit it).
    const bool bf16 = gemm_precision() == Precision::kBf16;
    ctx->saved_data["bf16"] = bf16;
    // Each direction's input frames in its own time order, time-major: [2, N, B, I]. The input
    // projections then write straight into the gate buffer (permuting rows commutes with the
    // GEMM, and x is a quarter of the projections' width).
    const auto rev = index.contiguous();
    const int64_t* rev_ptr = rev.data_ptr<int64_t>();
    const auto x_dirs = to_direction_order(x, I, 0, rev_ptr);
    const auto x_f = x_dirs[0], x_b = x_dirs[1];
    // gates [2, N, B, 4H]: direction-major, so each direction's frames are one matrix.
    auto gates = torch::empty({2, N, B, 4 * H}, x.options());
    {
      auto g_f = gates[0].view({N * B, 4 * H}), g_b = gates[1].view({N * B, 4 * H});
      threaded_mm_out(g_f, x_f.view({N * B, I}), w_ih_f.t(), b_ih_f + b_hh_f);
      threaded_mm_out(g_b, x_b.view({N * B, I}), w_ih_b.t(), b_ih_b + b_hh_b);
    }
    auto w_hh = torch::stack({w_hh_f, w_hh_b}).contiguous();  // [2, 4H, H]
    auto h = torch::zeros({2, N + 1, B, H}, x.options());     // h[:, 0] = h_{-1} = 0
    auto c = torch::zeros({2, N + 1, B, H}, x.options());
    auto tanh_c = torch::empty({2, N, B, H}, x.options());
    for_both_directions([&](int64_t d) {
      RecurrentWeights w(w_hh[d].data_ptr<float>(), B, H, /*backward=*/false, bf16);
      float* g = gates[d].data_ptr<float>();
      float* hd = h[d].data_ptr<float>();
      float* cd = c[d].data_ptr<float>();
      float* td = tanh_c[d].data_ptr<float>();
      const int64_t gate_step = B * 4 * H, state_step = B * H;
      for (int64_t t = 0; t < N; ++t) {
        float* g_t = g + t * gate_step;
        w.forward(hd + t * state_step, g_t);
        cell_activations(g_t, cd + t * state_step, cd + (t + 1) * state_step, td + t * state_step,
                         hd + (t + 1) * state_step, B, H);
      }
    });
    auto y = states_to_output(h, rev_ptr);
    ctx->save_for_backward({x_dirs, rev, w_ih_f, w_ih_b, w_hh, gates, h, c, tanh_c});
    return {y};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const bool bf16 = ctx->saved_data["bf16"].toBool();
    const PrecisionGuard precision(bf16 ? Precision::kBf16 : Precision::kFp32);
    auto saved = ctx->get_saved_variables();
    const auto &x_dirs = saved[0], &rev = saved[1], &w_ih_f = saved[2], &w_ih_b = saved[3],
               &w_hh = saved[4], &gates = saved[5], &h = saved[6], &c = saved[7],
               &tanh_c = saved[8];
    const int64_t N = x_dirs.size(1), B = x_dirs.size(2), I = x_dirs.size(3), H = w_hh.size(2);
    const int64_t* rev_ptr = rev.data_ptr<int64_t>();
    const auto x_f = x_dirs[0], x_b = x_dirs[1];
    // Output grads per direction in the direction's own time order: [2, N, B, H].
    const auto dh_out = to_direction_order(grad_outputs[0], H, H, rev_ptr);
    const auto& dy = grad_outputs[0];
    auto dgates = torch::empty({2, N, B, 4 * H}, dy.options());
    for_both_directions([&](int64_t d) {
      std::vector<float> dh_rec(static_cast<size_t>(B * H)), dc(static_cast<size_t>(B * H));
      const float* g = gates[d].data_ptr<float>();
      const float* tc = tanh_c[d].data_ptr<float>();
      const float* cd = c[d].data_ptr<float>();
      const float* dho = dh_out[d].data_ptr<float>();
      RecurrentWeights w(w_hh[d].data_ptr<float>(), B, H, /*backward=*/true, bf16);
      float* dg = dgates[d].data_ptr<float>();
      const int64_t gate_step = B * 4 * H, state_step = B * H;
      for (int64_t t = N - 1; t >= 0; --t) {
        float* dg_t = dg + t * gate_step;
        cell_backward(g + t * gate_step, tc + t * state_step, cd + t * state_step,
                      dho + t * state_step, dh_rec.data(), dc.data(), dg_t, B, H);
        w.backward(dg_t, dh_rec.data());  // dh_{t-1}
      }
    });
    // Weight grads over all frames at once.
    auto h_prev = h.narrow(1, 0, N).reshape({2, N * B, H});
    auto d_w_hh = torch::empty({2, 4 * H, H}, dy.options());
    for_both_directions([&](int64_t d) {
      auto out = d_w_hh[d];
      if (bf16) {
        bf16_mm_out(out, dgates[d].view({N * B, 4 * H}).t(), h_prev[d]);
      } else {
        at::mm_out(out, dgates[d].view({N * B, 4 * H}).t(), h_prev[d]);
      }
    });
    auto d_bias = dgates.sum({1, 2});  // [2, 4H]
    // The input projections' grads per direction, in the direction's frame order (x_f, x_b).
    auto dg_f = dgates[0].view({N * B, 4 * H}), dg_b = dgates[1].view({N * B, 4 * H});
    auto d_w_ih_f = threaded_mm(dg_f.t(), x_f.view({N * B, I}));  // [4H, I]
    auto d_w_ih_b = threaded_mm(dg_b.t(), x_b.view({N * B, I}));
    Tensor dx;
    if (ctx->needs_input_grad(0)) {
      const auto dx_f = threaded_mm(dg_f, w_ih_f).view({N, B, I});  // step order
      const auto dx_b = threaded_mm(dg_b, w_ih_b).view({N, B, I});
      dx = input_grad_from_directions(dx_f, dx_b, rev_ptr);
    }
    // b_ih and b_hh get the same gradient; separate tensors, as autograd may keep them as .grad.
    return {dx,       Tensor(),  d_w_ih_f,  d_w_hh[0],        d_bias[0], d_bias[0].clone(),
            d_w_ih_b, d_w_hh[1], d_bias[1], d_bias[1].clone()};
  }
};

// torch's LSTM parameters of layer 0 of a one-layer LSTM.
struct LstmWeights {
  Tensor w_ih, w_hh, b_ih, b_hh;
};
LstmWeights lstm_weights(torch::nn::LSTMImpl& lstm) {
  auto p = lstm.named_parameters(/*recurse=*/false);
  return {p["weight_ih_l0"], p["weight_hh_l0"], p["bias_ih_l0"], p["bias_hh_l0"]};
}

}  // namespace

torch::Tensor reverse_within_lengths(const torch::Tensor& x, const torch::Tensor& lengths) {
  return permute_frames(x, reversal_index(x.size(1), lengths, x.device()));
}

BiLstmEncoderImpl::BiLstmEncoderImpl(const BiLstmEncoderOptions& options_) : options(options_) {
  if (options.input_dim() < 1 || options.hidden() < 1 || options.layers() < 1) {
    throw std::invalid_argument("BiLstmEncoder: input_dim, hidden and layers must be >= 1");
  }
  int64_t in = options.input_dim();
  if (options.input_projection() > 0) {
    projection_ = register_module(
        "projection", torch::nn::Linear(options.input_dim(), options.input_projection()));
    in = options.input_projection();
  }
  forward_lstm = register_module("forward_lstm", torch::nn::ModuleList());
  backward_lstm = register_module("backward_lstm", torch::nn::ModuleList());
  for (int64_t l = 0; l < options.layers(); ++l) {
    const auto lstm_options = torch::nn::LSTMOptions(in, options.hidden()).batch_first(true);
    forward_lstm->push_back(torch::nn::LSTM(lstm_options));
    backward_lstm->push_back(torch::nn::LSTM(lstm_options));
    in = 2 * options.hidden();
  }
}

torch::Tensor BiLstmEncoderImpl::forward(const torch::Tensor& s0, const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("BiLstmEncoder: expected S0 [B, N, " +
                                std::to_string(options.input_dim()) + "], got " +
                                c10::str(s0.sizes()));
  }
  torch::Tensor x = projection_ ? projection_->forward(s0) : s0;
  const int64_t n = s0.size(1);
  const auto index = reversal_index(n, lengths, s0.device());
  // The hand-written layer is float32 on CPU; anything else takes torch's LSTM (same numbers).
  const bool fast = x.device().is_cpu() && x.scalar_type() == torch::kFloat;
  for (int64_t l = 0; l < options.layers(); ++l) {
    // torch's semantics: dropout on the outputs of every layer but the last.
    if (l > 0 && options.dropout() > 0) x = torch::dropout(x, options.dropout(), is_training());
    auto* fw_lstm = forward_lstm[l]->as<torch::nn::LSTM>();
    auto* bw_lstm = backward_lstm[l]->as<torch::nn::LSTM>();
    if (fast) {
      const auto f = lstm_weights(*fw_lstm), b = lstm_weights(*bw_lstm);
      x = BiLstmLayerFunction::apply(x, index, f.w_ih, f.w_hh, f.b_ih, f.b_hh, b.w_ih, b.w_hh,
                                     b.b_ih, b.b_hh)[0];
    } else {
      auto fw = std::get<0>(fw_lstm->forward(x));
      auto bw = std::get<0>(bw_lstm->forward(permute_frames(x, index)));
      x = torch::cat({fw, permute_frames(bw, index)}, 2);
    }
  }
  if (lengths.numel() == 0 || lengths.min().item<int64_t>() >= n) return x;  // no padding
  auto valid = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(s0.device()))
                   .unsqueeze(0) < lengths.to(torch::kLong).to(s0.device()).unsqueeze(1);
  return torch::where(valid.unsqueeze(2), x, torch::zeros_like(x));
}

void BiLstmEncoderImpl::pretty_print(std::ostream& stream) const {
  stream << "BiLstmEncoder(input=" << options.input_dim() << ", hidden=" << options.hidden()
         << "x2, layers=" << options.layers() << ", dropout=" << options.dropout()
         << ", input_projection=" << options.input_projection() << ")";
}

}  // namespace aislib::models

#include "bf16_panels.h"

#include <cstdlib>

// The kernels need GCC's target pragmas (clang-tidy's clang and the ASan build skip them and
// get the oneDNN path, as they skip the AVX-512 float panels).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__)
#define AISLIB_BF16_PANELS 1
#include <immintrin.h>
#endif

namespace aislib::models {

namespace {

constexpr int64_t kBf16PanelWidth = 16;  // fp32 lanes of one zmm accumulator

bool cpu_has_bf16_panels() {
#ifdef AISLIB_BF16_PANELS
  static const bool has = __builtin_cpu_supports("avx512bf16") != 0 &&
                          __builtin_cpu_supports("avx512bw") != 0 &&
                          __builtin_cpu_supports("avx512vl") != 0;
  return has;
#else
  return false;
#endif
}

}  // namespace

bool bf16_panels_available() {
  const char* env = std::getenv("AISLIB_BF16_PANELS");
  const bool off = env != nullptr && env[0] == '0' && env[1] == '\0';
  return !off && cpu_has_bf16_panels();
}

bool bf16_panels_fit(int64_t depth, int64_t cols) {
  return depth > 0 && cols > 0 && depth % kBf16PanelWidth == 0 && cols % kBf16PanelWidth == 0;
}

std::vector<uint16_t> pack_bf16_panels(const float* m, int64_t depth, int64_t cols,
                                       int64_t row_stride, int64_t col_stride) {
  std::vector<uint16_t> panels(static_cast<size_t>(depth * cols));
  for (int64_t c0 = 0; c0 < cols; c0 += kBf16PanelWidth) {
    uint16_t* panel = panels.data() + c0 * depth;
    for (int64_t i = 0; i < depth / 2; ++i) {
      for (int64_t c = 0; c < kBf16PanelWidth; ++c) {
        const float* column = m + (c0 + c) * col_stride;
        panel[(i * kBf16PanelWidth + c) * 2] = round_one_to_bf16(column[2 * i * row_stride]);
        panel[(i * kBf16PanelWidth + c) * 2 + 1] =
            round_one_to_bf16(column[(2 * i + 1) * row_stride]);
      }
    }
  }
  return panels;
}

#ifdef AISLIB_BF16_PANELS
#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512vl,avx512bf16")

namespace {

// out[r, 16v + j] (+)= sum_i x[r, i] M(i, 16v + j) for kRows rows and kVecs panels (the panels
// panel_stride apart): kRows * kVecs accumulators, each panel pair row loaded once per block.
template <int kRows, int kVecs>
[[gnu::always_inline]] inline void bf16_block(const uint16_t* panel, int64_t panel_stride,
                                              const uint16_t* x, int64_t depth, float* out,
                                              int64_t out_stride, bool accumulate) {
  __m512 acc[kRows][kVecs];
  for (int r = 0; r < kRows; ++r) {
    for (int v = 0; v < kVecs; ++v) {
      acc[r][v] = accumulate ? _mm512_loadu_ps(out + r * out_stride + kBf16PanelWidth * v)
                             : _mm512_setzero_ps();
    }
  }
  for (int64_t i = 0; i < depth / 2; ++i) {
    __m512bh m[kVecs];
    for (int v = 0; v < kVecs; ++v) {
      m[v] = (__m512bh)_mm512_loadu_si512(panel + v * panel_stride + i * 2 * kBf16PanelWidth);
    }
    for (int r = 0; r < kRows; ++r) {
      int pair = 0;  // x[r, 2i] in the low half, x[r, 2i + 1] in the high half
      std::memcpy(&pair, x + r * depth + 2 * i, sizeof pair);
      const auto a = (__m512bh)_mm512_set1_epi32(pair);
      for (int v = 0; v < kVecs; ++v) acc[r][v] = _mm512_dpbf16_ps(acc[r][v], a, m[v]);
    }
  }
  for (int r = 0; r < kRows; ++r) {
    for (int v = 0; v < kVecs; ++v) {
      _mm512_storeu_ps(out + r * out_stride + kBf16PanelWidth * v, acc[r][v]);
    }
  }
}

template <int kRows>
[[gnu::always_inline]] inline void bf16_rows(const uint16_t* panels, const uint16_t* x, float* out,
                                             int64_t depth, int64_t cols, bool accumulate) {
  const int64_t stride = kBf16PanelWidth * depth;
  int64_t c0 = 0;
  for (; c0 + 2 * kBf16PanelWidth <= cols; c0 += 2 * kBf16PanelWidth) {
    bf16_block<kRows, 2>(panels + c0 * depth, stride, x, depth, out + c0, cols, accumulate);
  }
  if (c0 < cols)
    bf16_block<kRows, 1>(panels + c0 * depth, stride, x, depth, out + c0, cols, accumulate);
}

}  // namespace

// 8 batch rows by 32 columns: 16 of the 32 zmm registers accumulate.
void panel_gemm_bf16(const uint16_t* panels, const uint16_t* x, float* out, int64_t batch,
                     int64_t depth, int64_t cols, bool accumulate) {
  int64_t b = 0;
  for (; b + 8 <= batch; b += 8) {
    bf16_rows<8>(panels, x + b * depth, out + b * cols, depth, cols, accumulate);
  }
  for (; b + 4 <= batch; b += 4) {
    bf16_rows<4>(panels, x + b * depth, out + b * cols, depth, cols, accumulate);
  }
  for (; b < batch; ++b)
    bf16_rows<1>(panels, x + b * depth, out + b * cols, depth, cols, accumulate);
}

int64_t round_to_bf16_native(const float* x, uint16_t* out, int64_t n) {
  if (!cpu_has_bf16_panels()) return 0;
  const __m512i exponent = _mm512_set1_epi32(0x7f800000);
  int64_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m512 lo = _mm512_loadu_ps(x + i), hi = _mm512_loadu_ps(x + i + 16);
    // Subnormal: exponent bits all zero, mantissa not.
    auto subnormal = [&](__m512 v) {
      const __m512i bits = _mm512_castps_si512(v);
      return _mm512_mask_cmpneq_epi32_mask(
          _mm512_cmpeq_epi32_mask(_mm512_and_si512(bits, exponent), _mm512_setzero_si512()),
          _mm512_and_si512(bits, _mm512_set1_epi32(0x007fffff)), _mm512_setzero_si512());
    };
    if ((subnormal(lo) | subnormal(hi)) != 0) {
      for (int64_t j = i; j < i + 32; ++j) out[j] = round_one_to_bf16(x[j]);
      continue;
    }
    // The second operand fills the low half.
    _mm512_storeu_si512(out + i, (__m512i)_mm512_cvtne2ps_pbh(hi, lo));
  }
  return i;
}

#pragma GCC pop_options
#else

void panel_gemm_bf16(const uint16_t* /*panels*/, const uint16_t* /*x*/, float* /*out*/,
                     int64_t /*batch*/, int64_t /*depth*/, int64_t /*cols*/, bool /*accumulate*/) {
  std::abort();  // bf16_panels_available() is false in this build
}

int64_t round_to_bf16_native(const float* /*x*/, uint16_t* /*out*/, int64_t /*n*/) { return 0; }

#endif

}  // namespace aislib::models

#pragma once
// bf16 twins of the Bi-LSTM's recurrent panel kernels (private to the models area), on
// AVX512_BF16's VDPBF16PS: bf16 x bf16 products accumulated in fp32, as oneDNN's bf16 GEMM.
// Per step the recurrent product is small ([16, 64] x [64, 256] at the quick scale), and oneDNN's
// dnnl_gemm_bf16bf16f32 is a general call that cannot keep W_hh packed from one step to the next;
// here W_hh is rounded and packed once per pass. Also a vector float -> bf16 conversion.
// Torch-free.

#include <cstdint>
#include <cstring>
#include <vector>

#include "aislib/models/precision.h"  // bf16_panels_available

namespace aislib::models {

/// Whether a product of depth `depth` and `cols` columns fits the kernels (both multiples of 16).
bool bf16_panels_fit(int64_t depth, int64_t cols);

/// M [depth, cols], M(r, c) = m[r * row_stride + c * col_stride], rounded to bf16 (to nearest
/// even) and packed for panel_gemm_bf16: panel p holds columns [16p, 16p + 16); within it, row
/// pair i is 16 lanes of (M(2i, c), M(2i + 1, c)). Requires bf16_panels_fit(depth, cols).
std::vector<uint16_t> pack_bf16_panels(const float* m, int64_t depth, int64_t cols,
                                       int64_t row_stride, int64_t col_stride);

/// out[B, cols] (+= where accumulate, else =) x[B, depth] M, with x bf16 row-major (row stride
/// depth), M packed by pack_bf16_panels and fp32 accumulation. Requires bf16_panels_available().
void panel_gemm_bf16(const uint16_t* panels, const uint16_t* x, float* out, int64_t batch,
                     int64_t depth, int64_t cols, bool accumulate);

/// One float to bf16 bits: round to nearest, ties to even; a NaN stays a (quiet) NaN.
inline uint16_t round_one_to_bf16(float x) {
  uint32_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  const uint32_t rounded = (bits + 0x7fffU + ((bits >> 16) & 1U)) >> 16;
  const bool nan = (bits & 0x7fffffffU) > 0x7f800000U;
  return static_cast<uint16_t>(nan ? ((bits >> 16) | 0x40U) : rounded);
}

/// Rounds the leading multiple of 32 of n floats to bf16 with VCVTNE2PS2BF16 where the CPU has
/// it, and returns how many it rounded (0 where it cannot run): the caller rounds the rest.
/// A block of 32 with a subnormal input goes through round_one_to_bf16 instead (the instruction
/// flushes subnormals to zero), so the bits are always round_one_to_bf16's.
int64_t round_to_bf16_native(const float* x, uint16_t* out, int64_t n);

}  // namespace aislib::models

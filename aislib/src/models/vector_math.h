#pragma once
// Elementwise float math that GCC vectorises (private to the models area): the Bi-LSTM cell and
// the AIS head's blend. The files using it build with -fno-trapping-math, without which the
// clamps below do not vectorise.

#include <cstdint>
#include <cstring>

namespace aislib::models {

// Marks an elementwise kernel to be built for AVX2+FMA as well, picked at load time where the
// CPU has it (GCC's function multiversioning; the default build targets plain x86-64).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__)
#define AISLIB_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define AISLIB_VECTOR_CLONES
#endif

// exp(x) in a branch-free form the compiler vectorises: Cephes' expf (range reduction by ln 2 in
// two parts, degree-5 polynomial, about 1 ulp). x is clamped to [-87, 88], where sigmoid and
// tanh have long saturated.
inline float gate_exp(float x) {
  x = x < -87.0f ? -87.0f : x;  // (not std::min/max: their reference form blocks vectorisation)
  x = x > 88.0f ? 88.0f : x;
  constexpr float kRound = 12582912.0f;  // 1.5 * 2^23: adding it rounds to an integer
  const float n = (x * 1.44269504088896341f + kRound) - kRound;
  const float r = (x - n * 0.693359375f) - n * -2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const float y = p * (r * r) + r + 1.0f;  // NaN when x is NaN, so a NaN input stays NaN
  // 2^n from its exponent bits; n in [-126, 127] here, except for a NaN x (converting NaN to an
  // integer is undefined behaviour, so that lane takes n = 0 and y carries the NaN).
  const float n_finite = n == n ? n : 0.0f;
  const int32_t bits = (static_cast<int32_t>(n_finite) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return y * scale;
}
inline float gate_sigmoid(float x) { return 1.0f / (1.0f + gate_exp(-x)); }
inline float gate_tanh(float x) { return 1.0f - 2.0f / (1.0f + gate_exp(2.0f * x)); }

}  // namespace aislib::models

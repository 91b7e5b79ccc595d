#pragma once
// The random-number generator of the schedules and the synthetic generator. Torch-free.
//
// std::mt19937_64's output sequence is fixed by the C++ standard, but the std distributions are
// not (libstdc++ and libc++ differ), so the helpers below draw from the raw 64-bit words: a given
// seed gives the same schedule and the same generated dataset on every platform.

#include <cmath>
#include <cstdint>
#include <random>

namespace aislib::schedules {

using Rng = std::mt19937_64;

/// Uniform double in [0, 1) from the top 53 bits of one draw.
inline double uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Uniform double in [lo, hi).
inline double uniform(Rng& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }

/// Uniform integer in [lo, hi] (inclusive), unbiased (rejection sampling). Requires lo <= hi.
inline int64_t uniform_int(Rng& rng, int64_t lo, int64_t hi) {
  const uint64_t range = static_cast<uint64_t>(hi - lo) + 1;  // 0 means the full 2^64 range
  if (range == 0) return static_cast<int64_t>(rng());
  const uint64_t limit = UINT64_MAX - UINT64_MAX % range;
  uint64_t x = rng();
  while (x >= limit) x = rng();
  return lo + static_cast<int64_t>(x % range);
}

/// True with probability p.
inline bool bernoulli(Rng& rng, double p) { return uniform01(rng) < p; }

/// Standard normal (Box–Muller; one value per call, two draws).
inline double normal(Rng& rng, double mean = 0.0, double stddev = 1.0) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]
  const double u2 = uniform01(rng);
  return mean + stddev * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

/// A seed for a sub-stream (e.g. clip i of a dataset), mixed with SplitMix64 so that nearby
/// (seed, index) pairs give unrelated streams.
inline uint64_t derive_seed(uint64_t seed, uint64_t index) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace aislib::schedules

#pragma once
// The precision of the models' GEMMs. fp32 everywhere, or bf16 GEMM operands with fp32
// accumulation and output (oneDNN's bf16 x bf16 -> f32 GEMM, on CPUs with AVX512_BF16); master
// weights, optimiser state, the LSTM cell state, the loss and sigma_d stay fp32 in both.
// Torch-free.

#include <string>
#include <vector>

namespace aislib::models {

enum class Precision { kFp32, kBf16 };

/// "fp32" | "bf16".
std::string precision_name(Precision precision);
/// Parses a precision name; throws std::invalid_argument listing the known names.
Precision parse_precision(const std::string& name);
/// The precision names, for config validation and CLI choices.
const std::vector<std::string>& precision_names();

/// Whether bf16 GEMMs run natively here: the CPU reports avx512_bf16 (oneDNN would otherwise
/// emulate them, slower than fp32) and AISLIB_DISABLE_BF16 is unset or "0". The environment
/// switch is read on every call, so tests can force the fallback.
bool bf16_supported();

/// Whether the Bi-LSTM's recurrent products in bf16 take aislib's own AVX512_BF16 panel kernels
/// here (for H a multiple of 16 and batch >= 2; else oneDNN's GEMM, as every other bf16 product):
/// a GCC x86-64 build on a CPU with avx512_bf16, and AISLIB_BF16_PANELS unset or not "0" (read
/// on every call, so that tests and benchmarks can compare the two).
bool bf16_panels_available();

/// The precision a request gets here: bf16 falls back to fp32 where !bf16_supported(), with a
/// warning that says why (`warning` gets its text; empty when there is no fallback).
Precision resolve_precision(Precision requested, std::string* warning = nullptr);
/// resolve_precision(parse_precision(name)): what a config or command-line request gets here.
Precision resolve_precision(const std::string& name);

/// The GEMM precision of this thread's model calls (fp32 unless a PrecisionGuard is alive).
/// Forward passes read it on entry and keep it for their backward.
Precision gemm_precision();

/// Sets this thread's GEMM precision for its lifetime (like torch's autocast guards); nests.
/// Takes the precision as given: resolve requests first (resolve_precision).
class PrecisionGuard {
 public:
  explicit PrecisionGuard(Precision precision);
  ~PrecisionGuard();
  PrecisionGuard(const PrecisionGuard&) = delete;
  PrecisionGuard& operator=(const PrecisionGuard&) = delete;

 private:
  Precision previous_;
};

}  // namespace aislib::models

#pragma once
// GEMMs that use all of torch's intra-op threads. torch hands a float GEMM to BLAS in one call,
// and OpenBLAS runs single-threaded here (OPENBLAS_NUM_THREADS=1, so that it does not fight
// torch's own threads), so without this one core does every matrix product of a training step.

#include <ATen/core/Tensor.h>

#include <cstdint>

namespace aislib::models {

/// a [M, K] · b [K, N] (+ bias [N], broadcast over rows) -> [M, N]. The rows of the product are
/// split over torch's threads, one BLAS call each; small products, non-float or non-CPU tensors
/// and calls from inside a parallel region run as one torch call. Under a bf16 gemm_precision()
/// (models/precision.h), float CPU operands are rounded to bf16 and multiplied by oneDNN with
/// fp32 accumulation and a float result, on torch's threads. Not differentiable: see `linear`.
at::Tensor threaded_mm(const at::Tensor& a, const at::Tensor& b, const at::Tensor& bias = {});

/// threaded_mm into `out` [M, N] (contiguous rows), e.g. a slice of a larger buffer.
void threaded_mm_out(at::Tensor& out, const at::Tensor& a, const at::Tensor& b,
                     const at::Tensor& bias = {});

/// torch::nn::functional::linear (x [..., in], weight [out, in], bias [out] or undefined ->
/// [..., out]) with its forward and backward GEMMs threaded by threaded_mm. Same numbers in fp32;
/// the precision of the forward call (gemm_precision()) is also its backward's.
at::Tensor linear(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias);

/// out [M, N] (rows contiguous) = a [M, K] · b [K, N] (+ bias [N]) with bf16 operands and fp32
/// accumulation, whatever this thread's gemm_precision(); for callers inside a parallel region,
/// whose threads do not inherit the caller's precision.
void bf16_mm_out(at::Tensor& out, const at::Tensor& a, const at::Tensor& b,
                 const at::Tensor& bias = {});

/// Rounds n floats to bf16 (round to nearest even; NaN stays NaN), as raw 16-bit patterns.
void round_to_bf16(const float* x, uint16_t* out, int64_t n);

/// Row-major c [M, N] (leading dimension ldc) = alpha op(a) op(b) + beta c, with a and b bf16
/// (op = transpose where trans_*; lda, ldb the row strides of a and b as stored) and fp32
/// accumulation and output: oneDNN's dnnl_gemm_bf16bf16f32, on torch's threads outside a
/// parallel region and on the calling thread inside one. Throws on a oneDNN error.
void gemm_bf16(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, float alpha,
               const uint16_t* a, int64_t lda, const uint16_t* b, int64_t ldb, float beta,
               float* c, int64_t ldc);

}  // namespace aislib::models

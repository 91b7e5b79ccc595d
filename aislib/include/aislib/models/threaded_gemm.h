#pragma once
// GEMMs that use all of torch's intra-op threads. torch hands a float GEMM to BLAS in one call,
// and OpenBLAS runs single-threaded here (OPENBLAS_NUM_THREADS=1, so that it does not fight
// torch's own threads), so without this one core does every matrix product of a training step.

#include <ATen/core/Tensor.h>

namespace aislib::models {

/// a [M, K] · b [K, N] (+ bias [N], broadcast over rows) -> [M, N]. The rows of the product are
/// split over torch's threads, one BLAS call each; small products, non-float or non-CPU tensors
/// and calls from inside a parallel region run as one torch call. Not differentiable: see
/// `linear` for that.
at::Tensor threaded_mm(const at::Tensor& a, const at::Tensor& b, const at::Tensor& bias = {});

/// threaded_mm into `out` [M, N] (contiguous rows), e.g. a slice of a larger buffer.
void threaded_mm_out(at::Tensor& out, const at::Tensor& a, const at::Tensor& b,
                     const at::Tensor& bias = {});

/// torch::nn::functional::linear (x [..., in], weight [out, in], bias [out] or undefined ->
/// [..., out]) with its forward and backward GEMMs threaded by threaded_mm. Same numbers.
at::Tensor linear(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias);

}  // namespace aislib::models

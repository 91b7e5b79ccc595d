#include "aislib/eval/metrics.h"

#include <ATen/Parallel.h>

#include <torch/torch.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace aislib::eval {
namespace {

std::string shape_of(const torch::Tensor& t) {
  std::string s = "[";
  for (int64_t i = 0; i < t.dim(); ++i) s += (i ? ", " : "") + std::to_string(t.size(i));
  return s + "]";
}

void check_pair(const torch::Tensor& pred, const torch::Tensor& gt, const char* what) {
  if (pred.dim() != 3 || !pred.sizes().equals(gt.sizes())) {
    throw std::invalid_argument(std::string(what) + ": pred and gt must both be [B, N, D], got " +
                                shape_of(pred) + " and " + shape_of(gt));
  }
}

torch::ScalarType float_type(const torch::Tensor& a, const torch::Tensor& b) {
  auto t = torch::promote_types(a.scalar_type(), b.scalar_type());
  return torch::isFloatingType(t) ? t : torch::kFloat;
}

/// lengths as [B] int64 on `device`, defaulting to N, checked to lie in [1, N].
torch::Tensor resolve_lengths(const torch::Tensor& lengths, int64_t B, int64_t N,
                              torch::Device device, const char* what) {
  if (!lengths.defined()) return torch::full({B}, N, torch::dtype(torch::kLong).device(device));
  if (lengths.dim() != 1 || lengths.size(0) != B) {
    throw std::invalid_argument(std::string(what) + ": lengths must be [B] = [" +
                                std::to_string(B) + "], got " + shape_of(lengths));
  }
  auto len = lengths.to(device, torch::kLong);
  if (B > 0 && (len.min().item<int64_t>() < 1 || len.max().item<int64_t>() > N)) {
    throw std::invalid_argument(std::string(what) + ": lengths must lie in [1, " +
                                std::to_string(N) + "]");
  }
  return len;
}

// STL1 on CPU by direct loops: subsequence i is compared at its own shifts |δ| <= L_i only, so
// the work is Σ_i (2 L_i + 1) L_i D instead of (2 max_i L_i + 1) N D for the vectorised form (one
// long hold made every frame pay for the longest shift range). Subsequences run in parallel.
// With by_dimension ([B, D], zeros), also each dimension's part at the chosen shifts.
template <typename T>
torch::Tensor stl1_cpu(const torch::Tensor& pred_in, const torch::Tensor& gt_in,
                       const torch::Tensor& key, const torch::Tensor& len,
                       torch::Tensor* by_dimension = nullptr) {
  const int64_t B = pred_in.size(0), N = pred_in.size(1), D = pred_in.size(2);
  auto pred = pred_in.contiguous();
  auto gt = gt_in.contiguous();
  auto key_c = key.contiguous();
  const T* p = pred.data_ptr<T>();
  const T* g = gt.data_ptr<T>();
  const bool* k = key_c.data_ptr<bool>();
  const int64_t* l = len.data_ptr<int64_t>();
  auto out = torch::zeros({B}, pred.options());
  T* o = out.data_ptr<T>();
  for (int64_t b = 0; b < B; ++b) {
    const int64_t n = l[b], last = n - 1;
    std::vector<int64_t> keys;
    for (int64_t t = 0; t < n; ++t) {
      if (k[b * N + t]) keys.push_back(t);
    }
    const int64_t segments = static_cast<int64_t>(keys.size()) - 1;
    if (segments < 1) continue;
    std::vector<T> best(segments);
    std::vector<int64_t> best_delta(segments, 0);
    const T* pb = p + b * N * D;
    const T* gb = g + b * N * D;
    at::parallel_for(0, segments, 1, [&](int64_t first, int64_t end) {
      for (int64_t i = first; i < end; ++i) {
        const int64_t s = keys[i], e = keys[i + 1], L = e - s;
        T lowest = std::numeric_limits<T>::infinity();
        for (int64_t delta = std::max(-L, -s); delta <= std::min(L, last - (e - 1)); ++delta) {
          T cost = 0;
          for (int64_t j = 0; j < L; ++j) {
            const T* gr = gb + (s + j) * D;
            const T* pr = pb + (s + j + delta) * D;
            T row = 0;
            for (int64_t d = 0; d < D; ++d) row += std::abs(gr[d] - pr[d]);
            cost += row;
          }
          if (cost < lowest) best_delta[i] = delta;
          lowest = std::min(lowest, cost);
        }
        best[i] = lowest;
      }
    });
    T total = 0;
    for (T v : best) total += v;
    o[b] = total / static_cast<T>(n);
    if (by_dimension == nullptr) continue;
    // Each dimension's L1 at the shift chosen above, subsequence by subsequence in order.
    T* bd = by_dimension->data_ptr<T>() + b * D;
    for (int64_t i = 0; i < segments; ++i) {
      const int64_t s = keys[i], L = keys[i + 1] - s;
      for (int64_t j = 0; j < L; ++j) {
        const T* gr = gb + (s + j) * D;
        const T* pr = pb + (s + j + best_delta[i]) * D;
        for (int64_t d = 0; d < D; ++d) bd[d] += std::abs(gr[d] - pr[d]);
      }
    }
    for (int64_t d = 0; d < D; ++d) bd[d] /= static_cast<T>(n);
  }
  return out;
}

/// The keyposes STL1 uses: keymask, frames 0 and lengths[b]-1, on real frames only. [B, N].
torch::Tensor stl1_keys(const torch::Tensor& keymask, const torch::Tensor& len, int64_t B,
                        int64_t N) {
  auto lopts = torch::dtype(torch::kLong).device(len.device());
  auto t = torch::arange(N, lopts).unsqueeze(0).expand({B, N});
  auto last = (len - 1).unsqueeze(1);
  return (keymask.to(len.device(), torch::kBool) | (t == 0) | (t == last)) & (t < len.unsqueeze(1));
}

void check_keymask(const torch::Tensor& keymask, int64_t B, int64_t N) {
  if (keymask.dim() != 2 || keymask.size(0) != B || keymask.size(1) != N) {
    throw std::invalid_argument("stl1: keymask must be [B, N] = [" + std::to_string(B) + ", " +
                                std::to_string(N) + "], got " + shape_of(keymask));
  }
}

}  // namespace

torch::Tensor stl1(const torch::Tensor& pred_in, const torch::Tensor& gt_in,
                   const torch::Tensor& keymask, const torch::Tensor& lengths,
                   int64_t max_elements) {
  check_pair(pred_in, gt_in, "stl1");
  const int64_t B = pred_in.size(0), N = pred_in.size(1), D = pred_in.size(2);
  check_keymask(keymask, B, N);
  const auto dtype = float_type(pred_in, gt_in);
  auto pred = pred_in.to(dtype);
  auto gt = gt_in.to(dtype);
  const auto dev = pred.device();
  auto len = resolve_lengths(lengths, B, N, dev, "stl1");
  if (B == 0 || N == 0) return torch::zeros({B}, pred.options());

  auto lopts = torch::dtype(torch::kLong).device(dev);
  auto t = torch::arange(N, lopts).unsqueeze(0).expand({B, N});
  auto last = (len - 1).unsqueeze(1);
  auto valid = t < len.unsqueeze(1);
  auto key = stl1_keys(keymask, len, B, N);
  if (dev.is_cpu() && (dtype == torch::kFloat || dtype == torch::kDouble)) {
    return dtype == torch::kFloat ? stl1_cpu<float>(pred, gt, key, len) : stl1_cpu<double>(pred, gt, key, len);
  }
  // l(t): the keypose that opens the subsequence frame t belongs to.
  auto prev = std::get<0>(torch::where(key, t, torch::full_like(t, -1)).cummax(1));
  // r(t), then the end (exclusive) of the subsequence starting at key s: r(s + 1).
  auto next =
      std::get<0>(torch::where(key, t, torch::full_like(t, N)).flip({1}).cummin(1)).flip({1});
  auto end = torch::cat({next.narrow(1, 1, N - 1), torch::full({B, 1}, N, lopts)}, 1);
  auto starts = key & (t < last);  // every keypose but the last opens a subsequence
  auto seg_len = torch::where(starts, end - t, torch::zeros_like(t));
  const int64_t max_len = seg_len.max().item<int64_t>();
  if (max_len == 0) return torch::zeros({B}, pred.options());

  // Frame t contributes to the subsequence opened at l(t); the last frame and padding go to a
  // discarded bin N.
  auto bin = torch::where(valid & (t < last), prev, torch::full_like(t, N));
  const auto inf = std::numeric_limits<double>::infinity();
  auto best = torch::full({B, N}, inf, pred.options());

  const int64_t num_shifts = 2 * max_len + 1;
  const int64_t per_shift = std::max<int64_t>(1, B * N * std::max<int64_t>(D, 1));
  const int64_t chunk = std::clamp<int64_t>(max_elements / per_shift, 1, num_shifts);
  for (int64_t first = 0; first < num_shifts; first += chunk) {
    const int64_t C = std::min(chunk, num_shifts - first);
    auto delta = torch::arange(first - max_len, first - max_len + C, lopts);  // [C]
    auto idx = t.narrow(0, 0, 1) + delta.unsqueeze(1);                        // [C, N]
    auto in_range = (idx.unsqueeze(0) >= 0) & (idx.unsqueeze(0) < len.view({B, 1, 1}));
    auto shifted = pred.index_select(1, idx.clamp(0, N - 1).flatten()).view({B, C, N, D});
    auto cost = (gt.unsqueeze(1) - shifted).abs().sum(-1);  // [B, C, N]
    cost = torch::where(in_range, cost, torch::zeros_like(cost));
    // Per-subsequence sums by scatter (no prefix-sum cancellation).
    auto sums = torch::zeros({B, C, N + 1}, pred.options());
    sums.scatter_add_(2, bin.unsqueeze(1).expand({B, C, N}), cost);
    sums = sums.narrow(2, 0, N);
    // δ is admissible for the subsequence [s, e) when |δ| <= e - s and [s+δ, e-1+δ] ⊂ [0, N_b-1].
    auto d = delta.view({1, C, 1});
    auto ok = starts.unsqueeze(1) & (d.abs() <= seg_len.unsqueeze(1)) & (t.unsqueeze(1) + d >= 0) &
              (end.unsqueeze(1) - 1 + d <= last.unsqueeze(1));
    sums = torch::where(ok, sums, torch::full_like(sums, inf));
    best = torch::minimum(best, std::get<0>(sums.min(1)));
  }
  auto total = torch::where(starts, best, torch::zeros_like(best)).sum(1);
  return total / len.to(dtype);
}

Stl1Parts stl1_parts(const torch::Tensor& pred_in, const torch::Tensor& gt_in,
                     const torch::Tensor& keymask, const torch::Tensor& lengths) {
  check_pair(pred_in, gt_in, "stl1");
  const int64_t B = pred_in.size(0), N = pred_in.size(1), D = pred_in.size(2);
  check_keymask(keymask, B, N);
  // On CPU in float64 unless both are float32, as stl1 computes on CPU.
  auto dtype = float_type(pred_in, gt_in);
  if (dtype != torch::kFloat) dtype = torch::kDouble;
  auto pred = pred_in.to(torch::kCPU, dtype);
  auto gt = gt_in.to(torch::kCPU, dtype);
  auto len = resolve_lengths(lengths, B, N, torch::kCPU, "stl1");
  Stl1Parts parts;
  parts.by_dimension = torch::zeros({B, D}, pred.options());
  if (B == 0 || N == 0) {
    parts.stl1 = torch::zeros({B}, pred.options());
    return parts;
  }
  const auto key = stl1_keys(keymask, len, B, N);
  parts.stl1 = dtype == torch::kFloat ? stl1_cpu<float>(pred, gt, key, len, &parts.by_dimension)
                                      : stl1_cpu<double>(pred, gt, key, len, &parts.by_dimension);
  return parts;
}

torch::Tensor stl1(const torch::Tensor& pred, const torch::Tensor& gt,
                   const std::vector<std::vector<int64_t>>& keys, const torch::Tensor& lengths) {
  check_pair(pred, gt, "stl1");
  const int64_t B = pred.size(0), N = pred.size(1);
  if (static_cast<int64_t>(keys.size()) != B) {
    throw std::invalid_argument("stl1: " + std::to_string(keys.size()) +
                                " keypose lists for a batch of " + std::to_string(B));
  }
  auto len = resolve_lengths(lengths, B, N, torch::kCPU, "stl1");
  auto mask = torch::zeros({B, N}, torch::kBool);
  auto acc = mask.accessor<bool, 2>();
  auto len_acc = len.accessor<int64_t, 1>();
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t k : keys[b]) {
      if (k < 0 || k >= len_acc[b]) {
        throw std::out_of_range("stl1: keypose " + std::to_string(k) + " of sequence " +
                                std::to_string(b) + " outside [0, " +
                                std::to_string(len_acc[b] - 1) + "]");
      }
      acc[b][k] = true;
    }
  }
  return stl1(pred, gt, mask.to(pred.device()), len.to(pred.device()));
}

torch::Tensor l1(const torch::Tensor& pred_in, const torch::Tensor& gt_in,
                 const torch::Tensor& lengths) {
  check_pair(pred_in, gt_in, "l1");
  const int64_t B = pred_in.size(0), N = pred_in.size(1);
  const auto dtype = float_type(pred_in, gt_in);
  auto diff = (gt_in.to(dtype) - pred_in.to(dtype)).abs().sum(-1);  // [B, N]
  auto len = resolve_lengths(lengths, B, N, diff.device(), "l1");
  auto valid = torch::arange(N, len.options()).unsqueeze(0) < len.unsqueeze(1);
  return torch::where(valid, diff, torch::zeros_like(diff)).sum(1) / len.to(dtype);
}

namespace {

/// NPSS pieces of sequences that all have T frames: x [B, T, D].
NpssParts npss_same_length(const torch::Tensor& pred, const torch::Tensor& gt) {
  // (Re X_k)^2 for k = 0..T-1. The input is real, so X_{T-k} = conj(X_k): the real FFT's
  // floor(T/2) + 1 bins give every bin (the rest mirrored), at half the cost of a complex FFT.
  auto power = [](const torch::Tensor& x) {
    const int64_t T = x.size(1);
    auto half = torch::real(torch::fft::rfft(x, c10::nullopt, /*dim=*/1)).square();
    if (T - T / 2 - 1 <= 0) return half.narrow(1, 0, T).contiguous();
    return torch::cat({half, half.narrow(1, 1, T - T / 2 - 1).flip({1})}, 1);
  };
  auto gt_power = power(gt), pred_power = power(pred);
  auto gt_total = gt_power.sum(1, /*keepdim=*/true);
  auto pred_total = pred_power.sum(1, true);
  auto normalised = [](const torch::Tensor& p, const torch::Tensor& total) {
    return torch::where(total > 0, p / torch::where(total > 0, total, torch::ones_like(total)),
                        torch::zeros_like(p));
  };
  auto gt_cdf = normalised(gt_power, gt_total).cumsum(1);
  auto pred_cdf = normalised(pred_power, pred_total).cumsum(1);
  NpssParts out;
  out.emd = (gt_cdf - pred_cdf).abs().sum(1);
  out.weight = gt_total.squeeze(1);
  return out;
}

}  // namespace

NpssParts npss_parts(const torch::Tensor& pred_in, const torch::Tensor& gt_in,
                     const torch::Tensor& lengths) {
  check_pair(pred_in, gt_in, "npss");
  const int64_t B = pred_in.size(0), N = pred_in.size(1), D = pred_in.size(2);
  const auto dtype = float_type(pred_in, gt_in);
  auto pred = pred_in.to(dtype), gt = gt_in.to(dtype);
  if (!lengths.defined()) return npss_same_length(pred, gt);
  auto len = resolve_lengths(lengths, B, N, torch::kCPU, "npss");
  NpssParts out;
  out.emd = torch::zeros({B, D}, pred.options());
  out.weight = torch::zeros({B, D}, pred.options());
  // One FFT per distinct length: zero padding would change the spectra.
  auto distinct = std::get<0>(torch::_unique(len));
  auto distinct_acc = distinct.accessor<int64_t, 1>();
  for (int64_t i = 0; i < distinct.size(0); ++i) {
    const int64_t L = distinct_acc[i];
    auto rows = torch::nonzero(len == L).flatten().to(pred.device());
    auto part = npss_same_length(pred.index_select(0, rows).narrow(1, 0, L),
                                 gt.index_select(0, rows).narrow(1, 0, L));
    out.emd.index_copy_(0, rows, part.emd);
    out.weight.index_copy_(0, rows, part.weight);
  }
  return out;
}

torch::Tensor npss(const torch::Tensor& pred, const torch::Tensor& gt,
                   const torch::Tensor& lengths) {
  auto parts = npss_parts(pred, gt, lengths);
  return (parts.emd * parts.weight).sum() / parts.weight.sum();
}

void NpssAccumulator::add(const NpssParts& parts) {
  weighted_emd_ += (parts.emd * parts.weight).sum().item<double>();
  weight_ += parts.weight.sum().item<double>();
}

double NpssAccumulator::value() const {
  return weight_ > 0 ? weighted_emd_ / weight_ : std::numeric_limits<double>::quiet_NaN();
}

torch::Tensor l2p(const torch::Tensor& pred_positions, const torch::Tensor& gt_positions,
                  const torch::Tensor& mean, const torch::Tensor& std) {
  if (pred_positions.dim() < 2 || !pred_positions.sizes().equals(gt_positions.sizes()) ||
      pred_positions.size(-1) != 3) {
    throw std::invalid_argument("l2p: positions must both be [..., J, 3], got " +
                                shape_of(pred_positions) + " and " + shape_of(gt_positions));
  }
  const int64_t values = pred_positions.size(-2) * 3;
  if (mean.numel() != values || std.numel() != values) {
    throw std::invalid_argument("l2p: mean and std must hold J*3 = " + std::to_string(values) +
                                " values, got " + std::to_string(mean.numel()) + " and " +
                                std::to_string(std.numel()));
  }
  const auto dtype = float_type(pred_positions, gt_positions);
  auto flat = [&](const torch::Tensor& x) {
    auto f = x.to(dtype).flatten(-2);
    return (f - mean.to(f.device(), dtype).flatten()) / std.to(f.device(), dtype).flatten();
  };
  return (flat(pred_positions) - flat(gt_positions)).square().sum(-1).sqrt().mean();
}

torch::Tensor l2q(const torch::Tensor& pred_quats, const torch::Tensor& gt_quats) {
  if (pred_quats.dim() < 2 || !pred_quats.sizes().equals(gt_quats.sizes()) ||
      pred_quats.size(-1) != 4) {
    throw std::invalid_argument("l2q: quaternions must both be [..., J, 4], got " +
                                shape_of(pred_quats) + " and " + shape_of(gt_quats));
  }
  const auto dtype = float_type(pred_quats, gt_quats);
  return (pred_quats.to(dtype) - gt_quats.to(dtype)).flatten(-2).square().sum(-1).sqrt().mean();
}

}  // namespace aislib::eval

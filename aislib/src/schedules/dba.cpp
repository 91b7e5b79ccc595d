#include "aislib/schedules/dba.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <tuple>

#include "aislib/core/error.h"

namespace aislib::schedules {

void DbaOptions::validate(std::vector<std::string>& errors) const {
  if (!(sigma0 > 0)) errors.push_back(fmt::format("dba.sigma0 must be > 0 (got {})", sigma0));
  if (num_scales < 1)
    errors.push_back(fmt::format("dba.num_scales must be >= 1 (got {})", num_scales));
  if (min_scales < 1 || min_scales > num_scales) {
    errors.push_back(
        fmt::format("dba.min_scales must be in 1..num_scales={} (got {})", num_scales, min_scales));
  }
  if (!(rest_threshold >= 0)) {
    errors.push_back(fmt::format("dba.rest_threshold must be >= 0 (got {})", rest_threshold));
  }
  if (!(track_radius > 0)) {
    errors.push_back(fmt::format("dba.track_radius must be > 0 (got {})", track_radius));
  }
  if (min_hold < 2) errors.push_back(fmt::format("dba.min_hold must be >= 2 (got {})", min_hold));
  if (min_gap < 1) errors.push_back(fmt::format("dba.min_gap must be >= 1 (got {})", min_gap));
  for (double w : weights) {
    if (!(w >= 0)) {
      errors.push_back(fmt::format("dba.weights must be >= 0 (got {})", w));
      break;
    }
  }
}

std::string DbaOptions::to_string() const {
  return fmt::format(
      "sigma0={} num_scales={} min_scales={} rest_threshold={} min_hold={} track_radius={} "
      "min_gap={} weights={}",
      sigma0, num_scales, min_scales, rest_threshold, min_hold, track_radius, min_gap,
      weights.empty() ? std::string("uniform") : fmt::format("[{} values]", weights.size()));
}

namespace {
// e_t = ||w ⊙ (x_{t+1} - x_t)||_2 in float64, one pass over contiguous rows (no [N, F] temporaries:
// at one hour of D = 596 those would be 200 MB each).
template <typename T>
void step_speeds(const torch::Tensor& x, const std::vector<double>& weights, double* out) {
  const int64_t n = x.size(0);
  const int64_t f = x.size(1);
  const T* data = x.data_ptr<T>();
  const bool weighted = !weights.empty();
  for (int64_t t = 0; t + 1 < n; ++t) {
    const T* a = data + t * f;
    const T* b = a + f;
    double total = 0;
    if (weighted) {
      for (int64_t d = 0; d < f; ++d) {
        const double v = weights[d] * (static_cast<double>(b[d]) - static_cast<double>(a[d]));
        total += v * v;
      }
    } else {
      for (int64_t d = 0; d < f; ++d) {
        const double v = static_cast<double>(b[d]) - static_cast<double>(a[d]);
        total += v * v;
      }
    }
    out[t] = std::sqrt(total);
  }
}
}  // namespace

torch::Tensor dba_speeds(const torch::Tensor& x, const std::vector<double>& weights) {
  if (x.dim() != 2) {
    throw core::DataError(fmt::format("DBA expects a [N, F] sequence, got {} dimensions", x.dim()));
  }
  const int64_t n = x.size(0);
  if (n < 2) throw core::DataError(fmt::format("DBA needs at least 2 frames, got {}", n));
  if (!weights.empty() && static_cast<int64_t>(weights.size()) != x.size(1)) {
    throw core::DataError(
        fmt::format("DBA weights have {} values but the sequence has {} dimensions", weights.size(),
                    x.size(1)));
  }
  torch::Tensor xc = x.to(torch::kCPU);
  if (xc.scalar_type() != torch::kDouble) xc = xc.to(torch::kFloat);
  xc = xc.contiguous();
  torch::Tensor e = torch::empty({n - 1}, torch::kDouble);
  if (xc.scalar_type() == torch::kDouble) {
    step_speeds<double>(xc, weights, e.data_ptr<double>());
  } else {
    step_speeds<float>(xc, weights, e.data_ptr<double>());
  }
  // Frames take the mean (motion) and the min (rest) of their two adjacent steps, so both ends of
  // a held pose have rest speed 0.
  const torch::Tensor left = torch::cat({e.slice(0, 0, 1), e});
  const torch::Tensor right = torch::cat({e, e.slice(0, n - 2, n - 1)});
  return torch::stack({(left + right) * 0.5, torch::minimum(left, right)});
}

namespace {
std::vector<double> scale_sigmas(const DbaOptions& options) {
  std::vector<double> sigmas(options.num_scales);
  for (int k = 0; k < options.num_scales; ++k) sigmas[k] = options.sigma0 * std::pow(2.0, k / 2.0);
  return sigmas;
}
}  // namespace

torch::Tensor dba_smooth(const torch::Tensor& speeds, const DbaOptions& options) {
  const auto sigmas = scale_sigmas(options);
  const int64_t k_count = static_cast<int64_t>(sigmas.size());
  const int64_t r_max = static_cast<int64_t>(std::ceil(4.0 * sigmas.back()));
  const int64_t width = 2 * r_max + 1;
  // One kernel per scale, zero-padded to the widest, so a single conv1d does every scale.
  torch::Tensor kernels = torch::zeros({k_count, 1, width}, torch::kDouble);
  auto acc = kernels.accessor<double, 3>();
  for (int64_t k = 0; k < k_count; ++k) {
    const int64_t radius = static_cast<int64_t>(std::ceil(4.0 * sigmas[k]));
    double total = 0;
    for (int64_t i = -radius; i <= radius; ++i) {
      const double w = std::exp(-0.5 * (i * i) / (sigmas[k] * sigmas[k]));
      acc[k][0][r_max + i] = w;
      total += w;
    }
    for (int64_t i = -radius; i <= radius; ++i) acc[k][0][r_max + i] /= total;
  }
  torch::Tensor input = speeds.to(torch::kDouble).reshape({speeds.size(0), 1, speeds.size(1)});
  // Replicate the edge values (longer than the clip when the kernel is wider than it).
  const int64_t n = speeds.size(1);
  torch::Tensor idx = torch::arange(-r_max, n + r_max, torch::kLong).clamp(0, n - 1);
  input = input.index_select(2, idx);
  // float32 convolution: several times faster than float64 on CPU; speeds need no more precision.
  return torch::conv1d(input.to(torch::kFloat), kernels.to(torch::kFloat)).to(torch::kDouble);
}

std::vector<int64_t> dba_keyposes(const torch::Tensor& x, const DbaOptions& options,
                                  DbaTrace* trace) {
  std::vector<std::string> errors;
  options.validate(errors);
  if (!errors.empty()) {
    throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
  }
  const int64_t n = x.size(0);
  const torch::Tensor smoothed = dba_smooth(dba_speeds(x, options.weights), options);
  const int k_count = options.num_scales;
  const auto sigmas = scale_sigmas(options);

  // Rest and strict-minimum masks of every scale at once: [K, N].
  const torch::Tensor motion = smoothed[0].contiguous();
  const torch::Tensor rest_speed = smoothed[1];
  const torch::Tensor threshold = motion.mean(1, /*keepdim=*/true) * options.rest_threshold;
  const torch::Tensor rest = (rest_speed <= threshold).contiguous();
  const double inf = std::numeric_limits<double>::infinity();
  const torch::Tensor pad = torch::full({k_count, 1}, inf, torch::kDouble);
  const torch::Tensor m_prev = torch::cat({pad, motion.slice(1, 0, n - 1)}, 1);
  const torch::Tensor m_next = torch::cat({motion.slice(1, 1), pad}, 1);
  const torch::Tensor strict = ((motion < m_prev) & (motion <= m_next) & ~rest).contiguous();
  auto rest_acc = rest.accessor<bool, 2>();
  auto strict_acc = strict.accessor<bool, 2>();
  auto motion_acc = motion.accessor<double, 2>();

  // Per scale: strict minima outside rest, and per rest run either both ends (a hold of at least
  // min_hold frames) or its slowest frame (a brief stop, e.g. a smooth turning point).
  std::vector<std::vector<int64_t>> minima(k_count);
  std::vector<std::vector<char>> minima_rest(k_count);
  for (int k = 0; k < k_count; ++k) {
    for (int64_t t = 0; t < n; ++t) {
      if (strict_acc[k][t]) {
        minima[k].push_back(t);
        minima_rest[k].push_back(0);
        continue;
      }
      if (!rest_acc[k][t]) continue;
      int64_t end = t;
      int64_t slowest = t;
      while (end + 1 < n && rest_acc[k][end + 1]) {
        ++end;
        if (motion_acc[k][end] < motion_acc[k][slowest]) slowest = end;
      }
      if (end - t + 1 >= options.min_hold) {
        minima[k].push_back(t);
        minima_rest[k].push_back(1);
        minima[k].push_back(end);
        minima_rest[k].push_back(1);
      } else {
        minima[k].push_back(slowest);
        minima_rest[k].push_back(0);
      }
      t = end;
    }
  }

  // Track minima from the coarsest scale to the finest by nearest neighbour, one to one.
  std::vector<DbaTrack> finished;
  std::vector<DbaTrack> live;
  for (int k = k_count - 1; k >= 0; --k) {
    const auto& m = minima[k];
    std::vector<DbaTrack> next;
    std::vector<char> used(m.size(), 0);
    if (!live.empty()) {
      const int64_t radius = std::max<int64_t>(
          1, static_cast<int64_t>(std::ceil(options.track_radius * sigmas[k + 1])));
      std::vector<std::tuple<int64_t, int64_t, size_t>> pairs;  // (distance, track, minimum)
      for (size_t i = 0; i < live.size(); ++i) {
        auto it = std::lower_bound(m.begin(), m.end(), live[i].frame - radius);
        for (; it != m.end() && *it <= live[i].frame + radius; ++it) {
          pairs.emplace_back(std::abs(*it - live[i].frame), static_cast<int64_t>(i),
                             static_cast<size_t>(it - m.begin()));
        }
      }
      std::sort(pairs.begin(), pairs.end());
      std::vector<char> matched(live.size(), 0);
      for (const auto& [dist, i, j] : pairs) {
        if (matched[i] || used[j]) continue;
        matched[i] = 1;
        used[j] = 1;
        DbaTrack t = live[i];
        t.frame = m[j];
        t.finest = k;
        t.num_scales += 1;
        t.rest = minima_rest[k][j];
        next.push_back(t);
      }
      for (size_t i = 0; i < live.size(); ++i) {
        if (!matched[i]) finished.push_back(live[i]);
      }
    }
    for (size_t j = 0; j < m.size(); ++j) {
      if (!used[j]) next.push_back({m[j], k, 1, static_cast<bool>(minima_rest[k][j])});
    }
    live = std::move(next);
  }
  finished.insert(finished.end(), live.begin(), live.end());

  // Persistent minima, strongest first, under the minimum gap (the ends are always in).
  std::vector<DbaTrack> kept;
  for (const auto& t : finished) {
    if (t.num_scales >= options.min_scales) kept.push_back(t);
  }
  std::sort(kept.begin(), kept.end(), [](const DbaTrack& a, const DbaTrack& b) {
    if (a.num_scales != b.num_scales) return a.num_scales > b.num_scales;
    if (a.finest != b.finest) return a.finest < b.finest;
    return a.frame < b.frame;
  });
  std::set<int64_t> keys{0, n - 1};
  for (const auto& t : kept) {
    auto it = keys.lower_bound(t.frame);
    if (it != keys.end() && *it - t.frame < options.min_gap) continue;
    if (it != keys.begin() && t.frame - *std::prev(it) < options.min_gap) continue;
    keys.insert(t.frame);
  }
  if (trace != nullptr) {
    trace->smoothed = smoothed;
    trace->minima = std::move(minima);
    std::sort(finished.begin(), finished.end(),
              [](const DbaTrack& a, const DbaTrack& b) { return a.frame < b.frame; });
    trace->tracks = std::move(finished);
  }
  return {keys.begin(), keys.end()};
}

DbaSchedule::DbaSchedule(DbaOptions options) : options_(std::move(options)) {
  std::vector<std::string> errors;
  options_.validate(errors);
  if (!errors.empty())
    throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
}

std::string DbaSchedule::describe() const { return "dba(" + options_.to_string() + ")"; }

std::vector<int64_t> DbaSchedule::select(const ScheduleInput& input, Rng& /*rng*/) const {
  return dba_keyposes(input.speed_features(), options_);
}

}  // namespace aislib::schedules

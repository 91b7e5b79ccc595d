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

// Both speed rows of x into out[2 * n]: the motion row, then the rest row (dba_speeds' layout).
// Plain loops on raw memory: DBA runs once per training window on the data worker, where a few
// dozen small torch ops cost more than the arithmetic (115 against about 15 µs per 64-frame
// window, docs/performance.md).
void speeds_into(const torch::Tensor& x, const std::vector<double>& weights, double* out) {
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
  torch::Tensor xc = x;
  if (xc.device().type() != torch::kCPU) xc = xc.to(torch::kCPU);
  if (xc.scalar_type() != torch::kDouble && xc.scalar_type() != torch::kFloat) {
    xc = xc.to(torch::kFloat);
  }
  xc = xc.contiguous();
  std::vector<double> e(static_cast<size_t>(n - 1));
  if (xc.scalar_type() == torch::kDouble) {
    step_speeds<double>(xc, weights, e.data());
  } else {
    step_speeds<float>(xc, weights, e.data());
  }
  // Frames take the mean (motion) and the min (rest) of their two adjacent steps, so both ends of
  // a held pose have rest speed 0.
  for (int64_t t = 0; t < n; ++t) {
    const double left = e[static_cast<size_t>(t == 0 ? 0 : t - 1)];
    const double right = e[static_cast<size_t>(t == n - 1 ? n - 2 : t)];
    out[t] = (left + right) * 0.5;
    out[n + t] = std::min(left, right);
  }
}

std::vector<double> scale_sigmas(const DbaOptions& options) {
  std::vector<double> sigmas(options.num_scales);
  for (int k = 0; k < options.num_scales; ++k) sigmas[k] = options.sigma0 * std::pow(2.0, k / 2.0);
  return sigmas;
}

// rows [R, n] smoothed at every scale into out [R, K, n] (row-major): normalised Gaussians
// truncated at 4σ, edges replicated, accumulated in float64.
void smooth_into(const double* rows, int64_t num_rows, int64_t n, const DbaOptions& options,
                 double* out) {
  const auto sigmas = scale_sigmas(options);
  const int64_t k_count = static_cast<int64_t>(sigmas.size());
  std::vector<double> kernel;
  for (int64_t k = 0; k < k_count; ++k) {
    const int64_t radius = static_cast<int64_t>(std::ceil(4.0 * sigmas[k]));
    kernel.assign(static_cast<size_t>(2 * radius + 1), 0.0);
    double total = 0;
    for (int64_t i = -radius; i <= radius; ++i) {
      const double w = std::exp(-0.5 * static_cast<double>(i * i) / (sigmas[k] * sigmas[k]));
      kernel[static_cast<size_t>(i + radius)] = w;
      total += w;
    }
    for (double& w : kernel) w /= total;
    for (int64_t r = 0; r < num_rows; ++r) {
      const double* in = rows + r * n;
      double* dst = out + (r * k_count + k) * n;
      for (int64_t t = 0; t < n; ++t) {
        double acc = 0;
        if (t - radius >= 0 && t + radius < n) {
          const double* base = in + t - radius;
          for (int64_t i = 0; i <= 2 * radius; ++i) acc += kernel[static_cast<size_t>(i)] * base[i];
        } else {
          for (int64_t i = -radius; i <= radius; ++i) {
            const int64_t j = std::clamp<int64_t>(t + i, 0, n - 1);
            acc += kernel[static_cast<size_t>(i + radius)] * in[j];
          }
        }
        dst[t] = acc;
      }
    }
  }
}
}  // namespace

torch::Tensor dba_speeds(const torch::Tensor& x, const std::vector<double>& weights) {
  torch::Tensor out = torch::empty({2, x.dim() == 2 ? x.size(0) : 0}, torch::kDouble);
  speeds_into(x, weights, out.data_ptr<double>());
  return out;
}

torch::Tensor dba_smooth(const torch::Tensor& speeds, const DbaOptions& options) {
  const torch::Tensor s = speeds.to(torch::kCPU, torch::kDouble).contiguous();
  const int64_t n = s.size(1);
  torch::Tensor out = torch::empty({s.size(0), options.num_scales, n}, torch::kDouble);
  smooth_into(s.data_ptr<double>(), s.size(0), n, options, out.data_ptr<double>());
  return out;
}

std::vector<int64_t> dba_keyposes(const torch::Tensor& x, const DbaOptions& options,
                                  DbaTrace* trace) {
  std::vector<std::string> errors;
  options.validate(errors);
  if (!errors.empty()) {
    throw core::Error(core::ErrorClass::kConfig, fmt::format("{}", fmt::join(errors, "; ")));
  }
  const int64_t n = x.dim() == 2 ? x.size(0) : 0;
  const int k_count = options.num_scales;
  const auto sigmas = scale_sigmas(options);
  std::vector<double> speeds(static_cast<size_t>(2 * n));
  speeds_into(x, options.weights, speeds.data());
  // [2, K, N]: motion at [0, k], rest speed at [1, k].
  std::vector<double> smoothed(static_cast<size_t>(2 * k_count * n));
  smooth_into(speeds.data(), 2, n, options, smoothed.data());
  auto motion = [&](int k, int64_t t) { return smoothed[static_cast<size_t>(k * n + t)]; };
  auto rest_speed = [&](int k, int64_t t) {
    return smoothed[static_cast<size_t>((k_count + k) * n + t)];
  };

  // Per scale: strict minima outside rest, and per rest run either both ends (a hold of at least
  // min_hold frames) or its slowest frame (a brief stop, e.g. a smooth turning point). A frame
  // rests when its rest speed is at most rest_threshold times the scale's mean motion speed.
  std::vector<std::vector<int64_t>> minima(k_count);
  std::vector<std::vector<char>> minima_rest(k_count);
  std::vector<char> rest(static_cast<size_t>(n));
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < k_count; ++k) {
    double mean = 0;
    for (int64_t t = 0; t < n; ++t) mean += motion(k, t);
    const double threshold = mean / static_cast<double>(n) * options.rest_threshold;
    for (int64_t t = 0; t < n; ++t) rest[static_cast<size_t>(t)] = rest_speed(k, t) <= threshold;
    for (int64_t t = 0; t < n; ++t) {
      const double m = motion(k, t);
      const double prev = t > 0 ? motion(k, t - 1) : inf;
      const double next = t + 1 < n ? motion(k, t + 1) : inf;
      if (m < prev && m <= next && !rest[static_cast<size_t>(t)]) {
        minima[k].push_back(t);
        minima_rest[k].push_back(0);
        continue;
      }
      if (!rest[static_cast<size_t>(t)]) continue;
      int64_t end = t;
      int64_t slowest = t;
      while (end + 1 < n && rest[static_cast<size_t>(end + 1)]) {
        ++end;
        if (motion(k, end) < motion(k, slowest)) slowest = end;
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
    trace->smoothed = torch::tensor(smoothed, torch::kDouble).reshape({2, k_count, n});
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

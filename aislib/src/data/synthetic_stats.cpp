// Style statistics of keyframed clips: held frames, values outside the keypose range, block gaps.
#include <fmt/format.h>

#include "aislib/core/error.h"
#include "aislib/data/synthetic.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/schedule.h"

namespace aislib::data {

StyleStatistics style_statistics(const std::vector<rig::Clip>& clips,
                                 const std::vector<std::vector<int64_t>>& all_keys,
                                 const StyleStatisticsOptions& options) {
  if (clips.empty()) throw core::DataError("style statistics need at least one clip");
  if (!all_keys.empty() && all_keys.size() != clips.size()) {
    throw core::DataError("style statistics: all_keys must have one entry per clip");
  }
  std::vector<torch::Tensor> relative;
  for (const auto& c : clips) {
    if (c.production_keys.empty()) {
      throw core::DataError("style statistics: clip '" + c.name + "' has no production keys");
    }
    relative.push_back(rig::make_root_relative(c.pose, c.schema, c.root_controller));
  }
  const auto normalizer = rig::Normalizer::fit(relative, clips.front().schema);

  StyleStatistics st;
  st.clips = static_cast<int64_t>(clips.size());
  std::vector<torch::Tensor> speeds;
  int64_t gaps = 0, gaps_5_10 = 0, gap_sum = 0;
  int64_t inner_frames = 0, outside_frames = 0, outside_values = 0, inner_values = 0;
  int64_t all_key_count = 0;
  for (size_t i = 0; i < clips.size(); ++i) {
    const auto& c = clips[i];
    const int64_t n = c.num_frames();
    st.frames += n;
    const torch::Tensor x = normalizer.normalise(relative[i].to(torch::kDouble));
    if (n >= 2) speeds.push_back(schedules::dba_speeds(x)[0]);
    const auto keys = schedules::finalize_keys(c.production_keys, n);
    st.block_keys += static_cast<int64_t>(keys.size());
    if (!all_keys.empty()) all_key_count += static_cast<int64_t>(all_keys[i].size());
    for (size_t k = 1; k < keys.size(); ++k) {
      const int64_t g = keys[k] - keys[k - 1];
      ++gaps;
      gap_sum += g;
      if (g >= 5 && g <= 10) ++gaps_5_10;
    }
    // l(t), r(t) for every frame; in-between frames are those with l(t) < t < r(t).
    std::vector<int64_t> prev(n), next(n);
    std::vector<int64_t> inner;
    size_t k = 0;
    for (int64_t t = 0; t < n; ++t) {
      while (k + 1 < keys.size() && keys[k + 1] <= t) ++k;
      prev[t] = keys[k];
      next[t] = keys[k] == t ? t : keys[k + 1];
      if (prev[t] != t) inner.push_back(t);
    }
    if (inner.empty()) continue;
    const torch::Tensor ti = torch::tensor(inner, torch::kLong);
    const torch::Tensor xt = x.index_select(0, ti);
    const torch::Tensor xp =
        x.index_select(0, torch::tensor(prev, torch::kLong).index_select(0, ti));
    const torch::Tensor xn =
        x.index_select(0, torch::tensor(next, torch::kLong).index_select(0, ti));
    const torch::Tensor lo = torch::minimum(xp, xn) - options.outside_tolerance;
    const torch::Tensor hi = torch::maximum(xp, xn) + options.outside_tolerance;
    const torch::Tensor out = (xt < lo) | (xt > hi);
    inner_frames += static_cast<int64_t>(inner.size());
    inner_values += out.numel();
    outside_values += out.sum().item<int64_t>();
    outside_frames += out.any(1).sum().item<int64_t>();
  }
  const torch::Tensor all_speeds = torch::cat(speeds);
  const double mean_speed = all_speeds.mean().item<double>();
  st.held_fraction =
      (all_speeds <= options.held_threshold * mean_speed).to(torch::kDouble).mean().item<double>();
  st.mean_block_gap = gaps ? static_cast<double>(gap_sum) / gaps : 0.0;
  st.gap_5_10_share = gaps ? static_cast<double>(gaps_5_10) / gaps : 0.0;
  st.outside_frames = inner_frames ? static_cast<double>(outside_frames) / inner_frames : 0.0;
  st.outside_values = inner_values ? static_cast<double>(outside_values) / inner_values : 0.0;
  st.keys_per_block_key =
      all_keys.empty() ? 0.0 : static_cast<double>(all_key_count) / st.block_keys;
  return st;
}

std::string format_style_statistics(const StyleStatistics& st,
                                    const StyleStatisticsOptions& options) {
  std::string out;
  out += fmt::format("  clips {}, frames {}, keyposes {} (with each clip's first and last frame)\n",
                     st.clips, st.frames, st.block_keys);
  out += fmt::format("  mean block gap {:.2f} frames; gaps of 5-10 frames: {:.1f}%\n",
                     st.mean_block_gap, 100 * st.gap_5_10_share);
  out += fmt::format("  held frames (pose speed <= {} x mean speed): {:.1f}%\n",
                     options.held_threshold, 100 * st.held_fraction);
  out += fmt::format(
      "  outside the [prev, next] keypose range (by > {}): {:.1f}% of in-between frames, {:.2f}% "
      "of their values\n",
      options.outside_tolerance, 100 * st.outside_frames, 100 * st.outside_values);
  if (st.keys_per_block_key > 0) {
    out += fmt::format("  keyed frames per keypose: {:.2f}\n", st.keys_per_block_key);
  }
  return out;
}

}  // namespace aislib::data

// DBA keypose extraction and STL1 + NPSS over 1 hour of production-style data at 24 fps, D = 596
// (the generator's clips, normalised as in training). The prediction scored is the ground truth
// plus noise (the metric's cost does not depend on the predictor).
//
//   bench_eval [--hours 1] [--threads 0] [--pose-dim 596]
//
// Output: BENCH lines (see bench_common.h).
#include <CLI/CLI.hpp>

#include "aislib/core/files.h"
#include "aislib/eval/metrics.h"
#include "aislib/schedules/dba.h"
#include "aislib/train/config.h"
#include "aislib/train/pipeline.h"
#include "bench_common.h"

using namespace aislib;

int main(int argc, char** argv) {
  CLI::App app{"DBA and STL1 + NPSS over 1 hour of 24-fps data"};
  double hours = 1;
  int64_t threads = 0, pose_dim = 596;
  app.add_option("--hours", hours, "amount of generated animation");
  app.add_option("--threads", threads, "torch intra-op threads (0: torch's default, all cores)");
  app.add_option("--pose-dim", pose_dim, "approximate D of the generated rig");
  CLI11_PARSE(app, argc, argv);
  core::tune_allocator();
  if (threads > 0) torch::set_num_threads(static_cast<int>(threads));

  train::DataConfig dc;
  dc.hours = hours;
  dc.pose_dim = pose_dim;
  const double tg = bench::now_s();
  auto clips = train::generate_training_clips(dc);
  std::vector<torch::Tensor> poses;
  int64_t frames = 0;
  for (const auto& c : clips) {
    poses.push_back(c.pose.to(torch::kFloat).contiguous());
    frames += c.num_frames();
  }
  const int64_t d = poses.at(0).size(1);
  std::fprintf(stderr, "generated %zu clips, %lld frames, D = %lld in %.1f s\n", clips.size(),
               static_cast<long long>(frames), static_cast<long long>(d), bench::now_s() - tg);
  const std::string ctx = fmt::format("threads={} clips={} frames={} D={}",
                                      torch::get_num_threads(), clips.size(), frames, d);

  // DBA on every clip (the Algo set's schedule and the training schedule's base).
  schedules::DbaOptions dba;
  std::vector<std::vector<int64_t>> keys;
  double t0 = bench::now_s();
  int64_t total_keys = 0;
  for (const auto& p : poses) {
    keys.push_back(schedules::dba_keyposes(p, dba));
    total_keys += static_cast<int64_t>(keys.back().size());
  }
  const double t_dba = bench::now_s() - t0;
  bench::report("dba_1h_s", t_dba * (3600.0 * 24 / static_cast<double>(frames)), "s",
                ctx + fmt::format(" measured_s={:.3f} keyposes={} load={:.2f}", t_dba, total_keys,
                                  bench::load_average()));

  // STL1 and NPSS on every clip as evaluate_sequences scores whole clips.
  torch::manual_seed(0);
  std::vector<torch::Tensor> preds;
  for (const auto& p : poses) preds.push_back(p + 0.05 * torch::randn_like(p));
  t0 = bench::now_s();
  double stl1_sum = 0;
  eval::NpssAccumulator npss;
  for (size_t i = 0; i < poses.size(); ++i) {
    auto gt = poses[i].unsqueeze(0), pred = preds[i].unsqueeze(0);
    stl1_sum +=
        eval::stl1(pred, gt, std::vector<std::vector<int64_t>>{keys[i]}).sum().item<double>();
    npss.add(eval::npss_parts(pred, gt));
  }
  const double t_metrics = bench::now_s() - t0;
  bench::report("stl1_npss_1h_s", t_metrics * (3600.0 * 24 / static_cast<double>(frames)), "s",
                ctx + fmt::format(" measured_s={:.3f} mean_stl1={:.4f} npss={:.4g} load={:.2f}",
                                  t_metrics, stl1_sum / static_cast<double>(poses.size()),
                                  npss.value(), bench::load_average()));
  return 0;
}

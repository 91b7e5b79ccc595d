// Inference of the AIS-BiLSTM at D = 596: latency of one 224-frame window (batch 1) and the
// throughput on a 10-minute shot at 24 fps cut into 224-frame windows (batched).
//
//   bench_infer [--frames 224] [--iters 30] [--threads 0] [--shot-minutes 10] [--shot-batch 16]
//
// Output: BENCH lines (see bench_common.h).
#include <CLI/CLI.hpp>

#include "aislib/core/files.h"
#include "aislib/geometry/rotations.h"
#include "aislib/models/builder.h"
#include "aislib/rig/masking.h"
#include "bench_common.h"

using namespace aislib;

namespace {

rig::MaskedBatch random_batch(const rig::RigSchema& schema, int64_t b, int64_t n) {
  const int64_t d = schema.pose_dim();
  auto poses = torch::rand({b, n, d}) * 2 - 1;
  for (int offset : schema.rotation_offsets()) {
    poses.narrow(2, offset, 6)
        .copy_(geometry::quat_to_sixd(geometry::quat_normalize(torch::randn({b, n, 4}))));
  }
  auto keymask = torch::rand({b, n}) < 0.1;
  return rig::make_masked_batch(poses, keymask, torch::full({b}, n, torch::kLong));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"AIS-BiLSTM inference latency (batch 1) and 10-minute shot throughput"};
  int64_t frames = 224, iters = 30, threads = 0, shot_batch = 16;
  double shot_minutes = 10;
  app.add_option("--frames", frames, "frames per window");
  app.add_option("--iters", iters, "timed batch-1 runs (median)")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "torch intra-op threads (0: torch's default, all cores)");
  app.add_option("--shot-minutes", shot_minutes, "length of the shot at 24 fps");
  app.add_option("--shot-batch", shot_batch, "windows per forward pass on the shot");
  std::string precision_name = "fp32";
  app.add_option("--precision", precision_name, "GEMM precision (ais infer --precision)")
      ->check(CLI::IsMember(aislib::models::precision_names()));
  CLI11_PARSE(app, argc, argv);
  core::tune_allocator();
  if (threads > 0) torch::set_num_threads(static_cast<int>(threads));
  const auto precision =
      aislib::models::resolve_precision(precision_name);
  const aislib::models::PrecisionGuard precision_guard(precision);

  config::ModelConfig config;
  config.rig.rotations = 96;  // D = 96*6 + 6*3 + 2 = 596
  config.rig.translations = 6;
  config.rig.scalars = 2;
  const auto schema = models::schema_from_config(config.rig);
  const int64_t d = schema.pose_dim();
  torch::manual_seed(0);
  auto model = models::build_model(config, schema);
  model->eval();
  torch::NoGradGuard no_grad;
  const std::string ctx =
      fmt::format("threads={} frames={} D={} precision={}", torch::get_num_threads(), frames, d,
                  aislib::models::precision_name(precision));

  auto one = random_batch(schema, 1, frames);
  for (int i = 0; i < 3; ++i) model->forward(one);
  std::vector<double> ms;
  for (int64_t i = 0; i < iters; ++i) {
    const double t0 = bench::now_s();
    auto out = model->forward(one);
    ms.push_back(1e3 * (bench::now_s() - t0));
  }
  const auto f1 =
      bench::ais_bilstm_flops(1, static_cast<double>(frames), static_cast<double>(d), 256, 2, 256);
  const double lat = bench::median(ms);
  bench::report("infer_latency_b1_ms", lat, "ms",
                ctx + fmt::format(" iters={} min_ms={:.2f} gflops={:.1f} load={:.2f}", iters,
                                  *std::min_element(ms.begin(), ms.end()), f1.forward / lat / 1e6,
                                  bench::load_average()));

  // The shot: ceil(T / N) windows, the last one padded (its length is the remainder).
  const int64_t total = static_cast<int64_t>(shot_minutes * 60 * 24);
  const int64_t windows = (total + frames - 1) / frames;
  auto shot = random_batch(schema, shot_batch, frames);
  const double t0 = bench::now_s();
  for (int64_t w = 0; w < windows; w += shot_batch) {
    const int64_t b = std::min(shot_batch, windows - w);
    if (b == shot_batch) {
      model->forward(shot);
    } else {
      model->forward(random_batch(schema, b, frames));
    }
  }
  const double dt = bench::now_s() - t0;
  bench::report("infer_shot_frames_per_s", static_cast<double>(total) / dt, "frames/s",
                ctx + fmt::format(" shot_frames={} windows={} batch={} seconds={:.3f} load={:.2f}",
                                  total, windows, shot_batch, dt, bench::load_average()));
  return 0;
}

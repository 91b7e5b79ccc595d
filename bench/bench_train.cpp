// End-to-end training throughput of the AIS-BiLSTM at the paper's shapes (batch 16, 224 frames,
// D = 596, Bi-LSTM 2 x (256 + 256), AIS head), the data pipeline included, as the trainer runs
// it: background batches (windows, DBA keyposes with augmentation, masking), forward, the
// uncertainty loss, backward, gradient clipping and Adam. Also the step's achieved GFLOP/s against
// the fp32 GEMM peak measured in the same run, and the peak RSS.
//
//   bench_train [--batch 16] [--frames 224] [--steps 8] [--warmup 2] [--threads 0] [--hours 0.1]
//   bench_train --export DIR    # the prepared clips and their DBA keys for bench/reference
//
// Output: BENCH lines (see bench_common.h).
#include <malloc.h>
#include <torch/csrc/autograd/profiler_legacy.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "aislib/core/files.h"
#include "aislib/models/builder.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/registry.h"
#include "aislib/train/config.h"
#include "aislib/train/loss.h"
#include "aislib/train/optimizer.h"
#include "aislib/train/pipeline.h"
#include "aislib/train/trainer.h"
#include "bench_common.h"

namespace fs = std::filesystem;
using namespace aislib;

namespace {

// A minimal .npy writer (format 1.0, little-endian, C order).
void write_npy(const std::string& path, const torch::Tensor& t) {
  auto c = t.contiguous();
  const char* descr = c.scalar_type() == torch::kFloat ? "<f4" : "<i8";
  std::string shape = "(";
  for (int64_t s : c.sizes()) shape += std::to_string(s) + ",";
  shape += ")";
  std::string header =
      "{'descr': '" + std::string(descr) + "', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY\x01\x00", 8);
  const uint16_t len = static_cast<uint16_t>(header.size());
  out.write(reinterpret_cast<const char*>(&len), 2);
  out << header;
  out.write(static_cast<const char*>(c.data_ptr()), static_cast<std::streamsize>(c.nbytes()));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"End-to-end AIS-BiLSTM training throughput (windows/s) at the paper's shapes"};
  int64_t batch = 16, frames = 224, steps = 8, warmup = 2, threads = 0, workers = 2, pose_dim = 596;
  double hours = 0.1;
  std::string export_dir, trace_path;
  bool no_peak = false, torch_optimizer = false;
  std::string precision_name = "fp32";
  app.add_option("--batch", batch, "windows per step");
  app.add_option("--frames", frames, "frames per window");
  app.add_option("--steps", steps, "timed steps")->check(CLI::PositiveNumber);
  app.add_option("--warmup", warmup, "untimed steps first");
  app.add_option("--threads", threads, "torch intra-op threads (0: torch's default, all cores)");
  app.add_option("--workers", workers, "background data threads (the trainer's train.workers)")
      ->check(CLI::Range(1, 64));
  app.add_option("--hours", hours, "generated training data (production-style, 24 fps)");
  app.add_option("--pose-dim", pose_dim, "approximate D of the generated rig");
  int64_t hidden = 256, width = 256;
  app.add_option("--hidden", hidden, "Bi-LSTM units per direction (paper 256; quick scale 64)");
  app.add_option("--width", width, "width of the head's MLPs (paper 256; quick scale 64)");
  app.add_option("--export", export_dir, "write the prepared clips and DBA keys (.npy) and exit");
  app.add_flag("--no-peak", no_peak, "skip the GEMM peak measurement");
  app.add_option("--precision", precision_name,
                 "GEMM precision of the step (train.precision), and of the peak it is compared to")
      ->check(CLI::IsMember(aislib::models::precision_names()));
  app.add_option("--trace", trace_path,
                 "write torch's op trace (chrome://tracing JSON) of the last warm-up step, which "
                 "is untimed; bench/trace_summary.py sums it up by op");
  app.add_flag("--torch-optimizer", torch_optimizer,
               "torch::optim::Adam and zero_grad instead of the trainer's fused Adam (an A/B)");
  CLI11_PARSE(app, argc, argv);
  if (!trace_path.empty() && warmup < 1) {
    std::fprintf(stderr, "--trace needs --warmup >= 1 (it profiles the last warm-up step)\n");
    return 2;
  }
  core::tune_allocator();           // as the ais CLI does
  core::use_single_malloc_arena();  // as ais train does
  if (threads > 0) torch::set_num_threads(static_cast<int>(threads));
  const auto precision = models::resolve_precision(precision_name);
  const models::PrecisionGuard precision_guard(precision);

  train::RunConfig config;
  config.data.source = "generated";
  config.data.hours = hours;
  config.data.pose_dim = pose_dim;
  config.data.window = frames;
  config.train.batch_size = batch;
  config.train.workers = workers;
  config.model.encoder.bilstm.hidden = hidden;
  config.model.head.mlp.width = width;
  config.schedule.name = "dba";
  config.schedule.augmentation = 2;
  const double t_data = bench::now_s();
  auto data = train::load_training_data(config);
  const int64_t d = data.schema.pose_dim();
  std::fprintf(stderr, "data: %zu clips, D = %lld, prepared in %.1f s\n", data.clips.size(),
               static_cast<long long>(d), bench::now_s() - t_data);

  if (!export_dir.empty()) {
    // Normalised clips (absolute, not root-relative) and their DBA keyposes, concatenated.
    fs::create_directories(export_dir);
    std::vector<torch::Tensor> poses;
    std::vector<int64_t> offsets = {0}, keys, key_offsets = {0};
    for (int c : data.train) {
      const auto& clip = data.clips[c];
      auto p = data.normalizer.normalise(clip.pose).to(torch::kFloat).contiguous();
      for (int64_t k : schedules::dba_keyposes(p, config.schedule.dba)) keys.push_back(k);
      poses.push_back(p);
      offsets.push_back(offsets.back() + p.size(0));
      key_offsets.push_back(static_cast<int64_t>(keys.size()));
    }
    write_npy(export_dir + "/poses.npy", torch::cat(poses));
    write_npy(export_dir + "/offsets.npy", torch::tensor(offsets, torch::kLong));
    write_npy(export_dir + "/keys.npy", torch::tensor(keys, torch::kLong));
    write_npy(export_dir + "/key_offsets.npy", torch::tensor(key_offsets, torch::kLong));
    std::fprintf(stderr, "exported %zu clips, %zu keys to %s\n", poses.size(), keys.size(),
                 export_dir.c_str());
    return 0;
  }

  torch::manual_seed(0);
  auto model = models::build_model(config.model, data.schema);
  train::PoseLoss loss{train::PoseLossOptions(d)};
  // The trainer's optimizer (fused Adam), or with --torch-optimizer torch's Adam and zero_grad.
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  if (torch_optimizer) {
    std::vector<torch::optim::OptimizerParamGroup> groups;
    groups.emplace_back(model->parameters(), std::make_unique<torch::optim::AdamOptions>(1e-3));
    groups.emplace_back(loss->sigma_parameters(),
                        std::make_unique<torch::optim::AdamOptions>(1e-3));
    optimizer =
        std::make_unique<torch::optim::Adam>(std::move(groups), torch::optim::AdamOptions(1e-3));
  } else {
    optimizer = train::make_optimizer(config.train.optim, *model, *loss);
  }

  // The data worker's CPU per batch, on this thread before the timed steps: with one core per
  // run (ais run --jobs 2 on 2 cores) it adds to every step. DBA + augmentation 2, as trained.
  {
    const auto schedule = schedules::make_schedule(config.schedule);
    std::vector<double> batch_s;
    for (int64_t s = 0; s < 40; ++s) {
      const double t0 = bench::now_s();
      train::make_training_batch(data, *schedule, s, 0, batch, frames);
      if (s >= 5) batch_s.push_back(bench::now_s() - t0);
    }
    bench::report(
        "data_batch_median_ms", 1e3 * bench::median(batch_s), "ms",
        fmt::format("batch={} frames={} D={} schedule=dba augmentation=2", batch, frames, d));
  }

  train::PipelineOptions po;
  po.batch_size = batch;
  po.window = frames;
  po.seed = 0;
  po.workers = workers;
  po.prefetch = config.train.prefetch;
  po.first_step = 0;
  po.last_step = warmup + steps;
  train::BatchPipeline pipeline(data, schedules::make_schedule(config.schedule), po);
  model->train();
  std::vector<double> step_s;
  double wait_before = 0, t_start = 0, cpu_start = 0, faults_start = 0;
  for (int64_t s = 0; s < warmup + steps; ++s) {
    if (s == warmup) {
      t_start = bench::now_s();
      cpu_start = bench::cpu_s();
      faults_start = bench::minor_faults();
      wait_before = pipeline.wait_seconds();
    }
    const double t0 = bench::now_s();
    // The last warm-up step: profiled, a step is slower, so it must not be timed.
    std::unique_ptr<torch::autograd::profiler::RecordProfile> trace;
    if (s == warmup - 1 && !trace_path.empty()) {
      trace = std::make_unique<torch::autograd::profiler::RecordProfile>(trace_path);
    }
    auto b = pipeline.next();
    auto out = model->forward(b.masked);
    auto l = loss->forward(out.p_pred, b.target, b.masked.valid, b.masked.keymask);
    if (torch_optimizer) {
      optimizer->zero_grad();
    } else {
      train::clear_gradients(*optimizer);
    }
    l.backward();
    torch::nn::utils::clip_grad_norm_(model->parameters(), config.train.optim.grad_clip);
    optimizer->step();
    if (s >= warmup) step_s.push_back(bench::now_s() - t0);
  }
  const double elapsed = bench::now_s() - t_start;
  const double cpu = bench::cpu_s() - cpu_start;
  const double faults = bench::minor_faults() - faults_start;
  const double wait = pipeline.wait_seconds() - wait_before;
  const auto flops = bench::ais_bilstm_flops(
      static_cast<double>(batch), static_cast<double>(frames), static_cast<double>(d),
      static_cast<double>(hidden), 2, static_cast<double>(width));
  const double med = bench::median(step_s);
  const std::string ctx = fmt::format("threads={} batch={} frames={} D={} precision={} load={:.2f}",
                                      torch::get_num_threads(), batch, frames, d,
                                      models::precision_name(precision), bench::load_average());
  bench::report("train_windows_per_s", static_cast<double>(batch * steps) / elapsed, "windows/s",
                ctx + fmt::format(" steps={} data_wait_fraction={:.3f}", steps, wait / elapsed));
  bench::report("train_step_median_ms", 1e3 * med, "ms", ctx);
  // Process CPU time per step (all threads, data workers included): less sensitive to load.
  bench::report("train_step_cpu_ms", 1e3 * cpu / static_cast<double>(steps), "ms", ctx);
  bench::report("train_step_page_faults", faults / static_cast<double>(steps), "faults", ctx);
  bench::report("train_step_gflop", flops.train_step() / 1e9, "GFLOP", ctx);
  const double achieved = flops.train_step() / med / 1e9;
  bench::report("train_step_gflops", achieved, "GFLOP/s", ctx);
  if (!no_peak) {
    const auto gemm = bench::gemm_peak_gflops(2048, 6, precision);
    const double peak = gemm.best();
    bench::report("gemm_peak_gflops", peak, "GFLOP/s",
                  ctx + (precision == models::Precision::kBf16
                             ? fmt::format(" n=2048 onednn_bf16={:.1f}", gemm.torch_mm)
                             : fmt::format(" n=2048 torch_mm={:.1f} threaded_mm={:.1f}",
                                           gemm.torch_mm, gemm.threaded)));
    bench::report("train_step_fraction_of_peak", achieved / peak, "ratio", ctx);
  }
  bench::report("train_peak_rss", bench::peak_rss_mib(), "MiB", ctx);
  return 0;
}

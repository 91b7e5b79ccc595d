// Forward and forward+backward time of a model at the paper's shapes (default: AIS-BiLSTM, batch
// 16, 224 frames, D = 596, 2 layers of 256 units per direction).
//   bench_model [--batch 16] [--frames 224] [--encoder bilstm] [--head ais] [--threads 0]
#include <fmt/format.h>
#include <malloc.h>
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <iostream>
#include <vector>

#include "aislib/core/files.h"
#include "aislib/geometry/rotations.h"
#include "aislib/models/builder.h"
#include "aislib/rig/masking.h"
#include "aislib/train/loss.h"

namespace {

struct Stats {
  double median_ms, mean_ms, min_ms;
};

template <typename F>
Stats time_it(int warmup, int iters, F&& f) {
  for (int i = 0; i < warmup; ++i) f();
  std::vector<double> ms;
  for (int i = 0; i < iters; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  double sum = 0;
  for (double m : ms) sum += m;
  return {ms[ms.size() / 2], sum / ms.size(), ms.front()};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Benchmark a model's forward and forward+backward pass"};
  int64_t batch = 16, frames = 224, rotations = 96, translations = 6, scalars = 2;
  int64_t hidden = 256, layers = 2;
  std::string encoder = "bilstm", head = "ais";
  int warmup = 2, iters = 10, threads = 0;
  bool default_malloc = false;
  app.add_option("--batch", batch, "sequences per batch");
  app.add_option("--frames", frames, "frames per sequence");
  app.add_option("--rotations", rotations, "6D blocks in the synthetic rig (default D = 596)");
  app.add_option("--translations", translations, "3-vectors in the synthetic rig");
  app.add_option("--scalars", scalars, "single values in the synthetic rig");
  app.add_option("--hidden", hidden, "Bi-LSTM units per direction");
  app.add_option("--layers", layers, "Bi-LSTM layers");
  app.add_option("--encoder", encoder, "registered encoder");
  app.add_option("--head", head, "registered head");
  app.add_option("--warmup", warmup, "untimed iterations");
  app.add_option("--iters", iters, "timed iterations")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "torch intra-op threads (0: torch default)");
  app.add_flag("--default-malloc", default_malloc,
               "keep glibc's default allocator settings (see docs/models.md: with them the "
               "backward pass spends most of its time in page faults)");
  CLI11_PARSE(app, argc, argv);
  if (!default_malloc) {
    // glibc returns freed heap tops and mid-sized blocks to the OS after every step, so each
    // backward pass re-faults gigabytes of pages. Keep them: big blocks only above 32 MiB are
    // mmap'ed, and the heap is trimmed only beyond 1 GiB of free top.
    aislib::core::tune_allocator();
  }
  if (threads > 0) torch::set_num_threads(threads);

  aislib::config::ModelConfig config;
  config.rig.rotations = rotations;
  config.rig.translations = translations;
  config.rig.scalars = scalars;
  config.encoder.name = encoder;
  config.encoder.bilstm.hidden = hidden;
  config.encoder.bilstm.layers = layers;
  config.head.name = head;
  const auto schema = aislib::models::schema_from_config(config.rig);
  const int64_t d = schema.pose_dim();

  torch::manual_seed(0);
  auto model = aislib::models::build_model(config, schema);
  aislib::train::PoseLoss loss{aislib::train::PoseLossOptions(d)};

  auto poses = torch::rand({batch, frames, d}) * 2 - 1;
  for (int offset : schema.rotation_offsets()) {
    poses.narrow(2, offset, 6)
        .copy_(aislib::geometry::quat_to_sixd(
            aislib::geometry::quat_normalize(torch::randn({batch, frames, 4}))));
  }
  // About one keypose in ten, as with a sparse block schedule.
  auto keymask = torch::rand({batch, frames}) < 0.1;
  auto mb =
      aislib::rig::make_masked_batch(poses, keymask, torch::full({batch}, frames, torch::kLong));

  const auto fwd = [&] {
    torch::NoGradGuard no_grad;
    model->eval();
    auto out = model->forward(mb);
    return out.p_pred.sum().item<float>();
  };
  const auto fwd_bwd = [&] {
    model->train();
    model->zero_grad();
    loss->zero_grad();
    auto out = model->forward(mb);
    loss->forward(out.p_pred, poses, mb.valid, mb.keymask).backward();
  };
  const auto f = time_it(warmup, iters, fwd);
  const auto fb = time_it(warmup, iters, fwd_bwd);

  std::cout << fmt::format(
      "model: encoder={} head={} D={} hidden={}x2 layers={} parameters={}\n"
      "input: batch={} frames={}  torch threads={}  warmup={} iters={}  allocator={}\n"
      "forward (no grad):  median {:.1f} ms  mean {:.1f} ms  min {:.1f} ms\n"
      "forward+backward:   median {:.1f} ms  mean {:.1f} ms  min {:.1f} ms\n",
      encoder, head, d, hidden, layers, aislib::models::count_parameters(*model), batch, frames,
      torch::get_num_threads(), warmup, iters, default_malloc ? "glibc default" : "tuned",
      f.median_ms, f.mean_ms, f.min_ms, fb.median_ms, fb.mean_ms, fb.min_ms);
  return 0;
}

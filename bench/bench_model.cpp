// Forward and forward+backward time of a model at the paper's shapes (default: AIS-BiLSTM, batch
// 16, 224 frames, D = 596, 2 layers of 256 units per direction).
//   bench_model [--batch 16] [--frames 224] [--encoder bilstm] [--head ais] [--threads 0]
//   bench_model --compare torch-lstm|unfused-head|both [--pairs 5]
// --compare times the library's forward+backward against the same model computed the way it was
// before an optimisation (torch::nn::LSTM per direction, or the AIS head's three MLPs one by one),
// alternating A B A B ..., and prints the median ratio (one BENCH line).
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
#include "aislib/models/ais_head.h"
#include "aislib/models/bilstm_encoder.h"
#include "aislib/models/builder.h"
#include "aislib/rig/masking.h"
#include "aislib/train/loss.h"

namespace {

struct Stats {
  double median_ms, mean_ms, min_ms;
  double cpu_median_ms;  ///< process CPU time (all threads): robust to other load on the machine
};

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

template <typename F>
Stats time_it(int warmup, int iters, F&& f) {
  for (int i = 0; i < warmup; ++i) f();
  std::vector<double> ms, cpu;
  for (int i = 0; i < iters; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_ms();
    f();
    cpu.push_back(cpu_ms() - c0);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  double sum = 0;
  for (double m : ms) sum += m;
  return {ms[ms.size() / 2], sum / ms.size(), ms.front(), cpu[cpu.size() / 2]};
}

// The model's forward as it was computed before the optimisations in docs/performance.md:
// torch::nn::LSTM per direction and layer (torch_lstm) and/or the AIS head's MLPs one by one
// (unfused_head); the rest as models::ModelImpl::forward.
torch::Tensor baseline_forward(aislib::models::ModelImpl& m, const aislib::rig::MaskedBatch& b,
                               bool torch_lstm, bool unfused_head) {
  using namespace aislib::models;
  torch::Tensor h;
  if (torch_lstm) {
    auto& enc = dynamic_cast<BiLstmEncoderImpl&>(*m.encoder);
    h = b.s0;
    for (size_t l = 0; l < enc.forward_lstm->size(); ++l) {
      auto fw = std::get<0>(enc.forward_lstm[l]->as<torch::nn::LSTM>()->forward(h));
      auto bw = std::get<0>(enc.backward_lstm[l]->as<torch::nn::LSTM>()->forward(
          reverse_within_lengths(h, b.lengths)));
      h = torch::cat({fw, reverse_within_lengths(bw, b.lengths)}, 2);
    }
    h = torch::where(b.valid.unsqueeze(2), h, torch::zeros_like(h));
  } else {
    h = m.encoder->forward(b.s0, b.lengths);
  }
  ModelOutput out;
  if (unfused_head) {
    auto& head = dynamic_cast<AisHeadImpl&>(*m.head);
    out.alpha = torch::sigmoid(head.mlp_alpha->forward(h));
    out.p_interp = lerp_keyposes(b.p_prev, b.p_next, out.alpha);
    out.p_synth = head.mlp_synth->forward(h);
    out.beta = torch::sigmoid(head.mlp_beta->forward(h));
    out.p_pred = lerp_keyposes(out.p_interp, out.p_synth, out.beta);
  } else {
    out = m.head->forward(h, b);
  }
  const auto valid3 = b.valid.unsqueeze(2);
  auto p = torch::where(b.keymask.unsqueeze(2), b.p_prev, out.p_pred);
  for (auto* t : {&out.alpha, &out.beta, &out.p_interp, &out.p_synth}) {
    *t = torch::where(valid3, *t, torch::zeros_like(*t));
  }
  return torch::where(valid3, p, torch::zeros_like(p));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Benchmark a model's forward and forward+backward pass"};
  int64_t batch = 16, frames = 224, rotations = 96, translations = 6, scalars = 2;
  int64_t hidden = 256, layers = 2;
  std::string encoder = "bilstm", head = "ais";
  int warmup = 2, iters = 10, threads = 0;
  bool default_malloc = false;
  std::string compare;
  int pairs = 5;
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
  app.add_option("--compare", compare, "torch-lstm | unfused-head | both: A/B against the old path")
      ->check(CLI::IsMember({"torch-lstm", "unfused-head", "both"}));
  app.add_option("--pairs", pairs, "A/B pairs for --compare");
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
  if (!compare.empty()) {
    const bool torch_lstm = compare != "unfused-head", unfused = compare != "torch-lstm";
    const auto old_fwd_bwd = [&] {
      model->train();
      model->zero_grad();
      loss->zero_grad();
      auto p = baseline_forward(*model, mb, torch_lstm, unfused);
      loss->forward(p, poses, mb.valid, mb.keymask).backward();
    };
    // Same numbers both ways (the tests check the gradients; here the forward, as a guard).
    {
      torch::NoGradGuard g;
      const double diff =
          (baseline_forward(*model, mb, torch_lstm, unfused) - model->forward(mb).p_pred).abs().max().item<double>();
      std::cout << fmt::format("max |new - old| forward = {:.3g}\n", diff);
    }
    std::vector<double> ratios, t_new, t_old, cpu_ratios;
    for (int p = 0; p < pairs; ++p) {
      const auto a = time_it(1, iters, fwd_bwd);
      const auto b = time_it(1, iters, old_fwd_bwd);
      t_new.push_back(a.median_ms);
      t_old.push_back(b.median_ms);
      ratios.push_back(b.median_ms / a.median_ms);
      cpu_ratios.push_back(b.cpu_median_ms / a.cpu_median_ms);
      std::cout << fmt::format("pair {}: new {:.1f} ms (cpu {:.1f}), old ({}) {:.1f} ms (cpu {:.1f})\n", p,
                               a.median_ms, a.cpu_median_ms, compare, b.median_ms, b.cpu_median_ms);
    }
    std::sort(ratios.begin(), ratios.end());
    std::sort(cpu_ratios.begin(), cpu_ratios.end());
    std::sort(t_new.begin(), t_new.end());
    std::sort(t_old.begin(), t_old.end());
    double load = 0;
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {
      if (std::fscanf(f, "%lf", &load) != 1) load = 0;
      std::fclose(f);
    }
    std::cout << fmt::format(
        "BENCH speedup_vs_{} value={:.4g} unit=ratio cpu_time_ratio={:.4g} new_ms={:.1f} old_ms={:.1f} pairs={} "
        "threads={} batch={} frames={} load={:.2f}\n",
        compare, ratios[ratios.size() / 2], cpu_ratios[cpu_ratios.size() / 2], t_new[t_new.size() / 2],
        t_old[t_old.size() / 2], pairs,
        torch::get_num_threads(), batch, frames, load);
    return 0;
  }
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

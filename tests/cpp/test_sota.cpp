// The state-of-the-art baselines (Δ-Interpolator, CITL, CondMDI): the shared model checks on
// each one's own configuration, their defining properties, learning on a small dataset, and
// CondMDI's sampler reproducing the keyposes it is conditioned on.
#include <chrono>
#include <cmath>
#include <map>

#include "aislib/config/reader.h"
#include "aislib/geometry/rotations.h"
#include "aislib/models/attention.h"
#include "aislib/models/builder.h"
#include "aislib/models/condmdi.h"
#include "aislib/models/delta_interpolator.h"
#include "aislib/models/registry.h"
#include "aislib/rig/masking.h"
#include "aislib/train/experiment.h"
#include "aislib/train/loss.h"
#include "model_checks.h"
#include "support.h"

using namespace aislib;

namespace {

/// D = 12: one 6D rotation, two translations; each baseline at toy sizes, no dropout.
config::ModelConfig sota_config(const std::string& system) {
  config::ModelConfig c;
  c.rig.rotations = 1;
  c.rig.translations = 2;
  if (system == "delta") {
    c.encoder.name = "delta_interpolator";
    auto& d = c.encoder.delta_interpolator;
    d.width = 32;
    d.blocks = 2;
    d.heads = 4;
    d.dropout = 0.0;
    d.embedding_dim = 8;
    d.table_size = 16;
    c.head.name = "slerp_offset";
    c.head.mlp.depth = 1;  // the original's linear output heads
  } else if (system == "citl" || system == "citl_conv") {
    c.encoder.name = "citl";
    auto& t = c.encoder.citl;
    t.width = 32;
    t.heads = 4;
    t.encoder_layers = t.generator_layers = t.decoder_layers = 1;
    t.feedforward = 64;
    t.dropout = 0.0;
    t.max_distance = 16;
    t.decoder_conv = system == "citl_conv" ? 3 : 0;  // the released code's temporal convolutions
    c.head.name = "direct";
    c.head.mlp.depth = 1;
  } else {
    c.encoder.name = "identity";
    c.head.name = "condmdi";
    auto& d = c.head.condmdi;
    d.width = 16;
    d.multipliers = {1, 2};
    d.groups = 4;
    d.dropout = 0.0;
    d.diffusion_steps = 100;
    d.sample_steps = 10;
    d.sampler = system == "condmdi_ddpm" ? "ddpm" : "ddim";
  }
  return c;
}

rig::RigSchema schema() { return models::schema_from_config(sota_config("delta").rig); }

/// Smooth motion: a rotation about z and six translation channels, each a sum of two sinusoids
/// with random phases. [b, n, 12].
torch::Tensor smooth_poses(int64_t b, int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  auto t = torch::arange(n, torch::kFloat32).view({1, n, 1}) / static_cast<double>(n);
  auto phase = torch::rand({b, 1, 7}) * 6.28;
  auto amp = torch::rand({b, 1, 7}) * 0.6 + 0.2;
  auto curves = amp * (torch::sin(6.0 * t + phase) + 0.4 * torch::sin(13.0 * t + 2 * phase));
  auto angle = curves.narrow(2, 0, 1);
  auto zero = torch::zeros_like(angle);
  auto sixd = torch::cat({angle.cos(), angle.sin(), zero, -angle.sin(), angle.cos(), zero}, 2);
  return torch::cat({sixd, curves.narrow(2, 1, 6)}, 2);
}

/// Keyposes every `interval` frames (and the last), or random with ~`interval`-frame spacing.
rig::MaskedBatch masked(const torch::Tensor& poses, int64_t interval, bool random,
                        torch::Tensor lengths = {}) {
  const int64_t b = poses.size(0), n = poses.size(1);
  auto keymask = random ? torch::rand({b, n}) < 1.0 / static_cast<double>(interval)
                        : (torch::arange(n) % interval == 0).unsqueeze(0).expand({b, n});
  if (!lengths.defined()) lengths = torch::full({b}, n, torch::kLong);
  return rig::make_masked_batch(poses, keymask.clone(), lengths);
}

/// Adam on plain L1 over the in-between frames through forward_train; returns the mean loss of
/// the first and of the last `window` steps.
std::pair<double, double> learn(models::Model& model, const torch::Tensor& poses,
                                const rig::MaskedBatch& batch, int steps, double lr, int window) {
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(lr));
  const auto frames =
      train::loss_frame_mask(batch.valid, batch.keymask, train::LossFrames::kNonKeyposes);
  double first = 0, last = 0;
  for (int step = 0; step < steps; ++step) {
    auto loss = train::frame_l1(model->forward_train(batch, poses).p_pred, poses, frames);
    const double v = loss.item<double>();
    if (step < window) first += v / window;
    if (step >= steps - window) last += v / window;
    adam.zero_grad();
    loss.backward();
    adam.step();
  }
  return {first, last};
}

double key_error(const torch::Tensor& pred, const torch::Tensor& poses,
                 const rig::MaskedBatch& batch) {
  auto keys = batch.keymask.unsqueeze(2).expand_as(poses);
  return (pred - poses).abs().masked_select(keys).mean().item<double>();
}

}  // namespace

TEST_CASE("each baseline passes the shared model checks on its own configuration", "[sota]") {
  const auto s = schema();
  torch::manual_seed(4);
  auto poses = smooth_poses(3, 20, 4);
  auto batch = masked(poses, 4, true, torch::tensor({20, 17, 11}, torch::kLong));
  for (const std::string system : {"delta", "citl", "citl_conv", "condmdi_ddim", "condmdi_ddpm"}) {
    INFO(system);
    testing::check_model_contract(sota_config(system), s, batch, "sota_" + system);
  }
}

TEST_CASE("frame_masks reads the key frames, l(t) and r(t) back from S0", "[sota]") {
  torch::manual_seed(8);
  auto poses = smooth_poses(3, 15, 8);
  auto batch = masked(poses, 3, true, torch::tensor({15, 9, 4}, torch::kLong));
  const auto m = models::frame_masks(batch.s0, batch.lengths);
  CHECK(torch::equal(m.valid, batch.valid));
  CHECK(torch::equal(m.keymask, batch.keymask));
  CHECK(torch::equal(m.prev_index, batch.prev_index));
  CHECK(torch::equal(m.next_index, batch.next_index));
}

TEST_CASE("the baselines predict a sequence the same alone or padded beside a longer one",
          "[sota]") {
  const auto s = schema();
  auto long_poses = smooth_poses(1, 23, 1), short_poses = smooth_poses(1, 13, 2);
  auto short_keys = rig::keymask_from_indices({0, 4, 9, 12}, 13).unsqueeze(0);
  auto alone = rig::make_masked_batch(short_poses, short_keys, torch::tensor({13}));
  auto padded_poses = torch::full({2, 23, s.pose_dim()}, 1e6f);
  padded_poses[0].copy_(long_poses[0]);
  padded_poses[1].narrow(0, 0, 13).copy_(short_poses[0]);
  auto padded_keys = torch::zeros({2, 23}, torch::kBool);
  padded_keys[0] = torch::arange(23) % 5 == 0;
  padded_keys[1].narrow(0, 0, 13).copy_(short_keys[0]);
  auto padded = rig::make_masked_batch(padded_poses, padded_keys, torch::tensor({23, 13}));
  for (const std::string system : {"delta", "citl", "citl_conv"}) {
    INFO(system);
    torch::manual_seed(1);
    auto model = models::build_model(sota_config(system), s);
    model->eval();
    torch::NoGradGuard g;
    auto a = model->forward(alone).p_pred[0];
    auto p = model->forward(padded).p_pred[1];
    CHECK((a - p.narrow(0, 0, 13)).abs().max().item<float>() <= 1e-5);
    CHECK(p.narrow(0, 13, 10).abs().max().item<float>() == 0);
  }
  // The diffusion denoiser (one batch-independent step): convolutions and group norm see real
  // frames only.
  torch::manual_seed(1);
  auto model = models::build_model(sota_config("condmdi_ddim"), s);
  model->eval();
  torch::NoGradGuard g;
  auto head = std::dynamic_pointer_cast<models::CondMdiHeadImpl>(model->head);
  REQUIRE(head);
  auto x_alone = torch::randn({1, 13, s.pose_dim()});
  auto x_padded = torch::randn({2, 23, s.pose_dim()});
  x_padded[1].narrow(0, 0, 13).copy_(x_alone[0]);
  x_padded[1].narrow(0, 13, 10).zero_();
  auto h_alone = model->encoder->forward(alone.s0, alone.lengths);
  auto h_padded = model->encoder->forward(padded.s0, padded.lengths);
  auto a = head->denoise(x_alone, torch::tensor({7}), h_alone, alone.valid)[0];
  auto p = head->denoise(x_padded, torch::tensor({3, 7}), h_padded, padded.valid)[1];
  CHECK((a - p.narrow(0, 0, 13)).abs().max().item<float>() <= 1e-5);
}

TEST_CASE("Δ-Interpolator: context relative to the last keypose, delta on top of SLERP", "[sota]") {
  const auto s = schema();
  torch::manual_seed(2);
  auto poses = smooth_poses(2, 21, 2);
  auto batch = masked(poses, 5, false);
  auto model = models::build_model(sota_config("delta"), s);
  model->eval();
  torch::NoGradGuard g;
  // A constant added to every slot of every frame leaves the relative context, hence the
  // encoding and the delta, unchanged: the prediction moves by exactly that constant (up to the
  // SLERP of the rotation slots, which are not shifted here).
  auto shift = torch::zeros({1, 1, s.pose_dim()});
  shift.narrow(2, 6, 6).fill_(0.75);
  auto shifted = rig::make_masked_batch(poses + shift, batch.keymask, batch.lengths);
  auto h = model->encoder->forward(batch.s0, batch.lengths);
  auto h_shifted = model->encoder->forward(shifted.s0, shifted.lengths);
  CHECK((h - h_shifted).abs().max().item<float>() <= 1e-4);
  auto diff = model->forward(shifted).p_pred - model->forward(batch).p_pred;
  CHECK((diff - shift.expand_as(diff)).abs().max().item<float>() <= 1e-4);
  // The output is the SLERP of the keyposes plus the encoder's delta.
  auto out = model->forward(batch);
  REQUIRE(out.p_interp.defined());
  auto keys = batch.keymask.unsqueeze(2).expand_as(poses);
  CHECK(torch::allclose(out.p_pred.masked_select(~keys),
                        (out.p_interp + out.p_synth).masked_select(~keys)));
}

TEST_CASE("cosine schedule and respaced timesteps", "[sota]") {
  const int64_t steps = 1000;
  auto abar = models::cosine_alpha_bar(steps);
  const double s = 0.008;
  auto f = [&](double u) { return std::pow(std::cos((u / steps + s) / (1 + s) * M_PI / 2), 2); };
  // Without clipping abar_t = f(t + 1) / f(0); the 0.999 clip only acts at the very end.
  for (int64_t t : {0, 1, 250, 500, 900}) {
    INFO("t = " << t);
    CHECK(abar[t].item<double>() == Approx(f(t + 1) / f(0)).epsilon(1e-9));
  }
  CHECK(abar[steps - 1].item<double>() < 1e-6);
  CHECK((abar.narrow(0, 1, steps - 1) < abar.narrow(0, 0, steps - 1)).all().item<bool>());
  CHECK(models::respaced_timesteps(1000, 5) == std::vector<int64_t>{0, 250, 500, 749, 999});
  CHECK(models::respaced_timesteps(10, 10) == std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
  CHECK(models::respaced_timesteps(10, 1) == std::vector<int64_t>{9});
}

TEST_CASE("baseline config sections are validated with their YAML paths", "[sota]") {
  auto doc = config::Document::from_string(
      "model:\n"
      "  encoder:\n"
      "    name: citl\n"
      "    citl: {width: 30, heads: 8, decoder_conv: 4}\n"
      "    delta_interpolator: {embedding_dim: 5}\n"
      "  head:\n"
      "    name: condmdi\n"
      "    condmdi: {sample_steps: 20, diffusion_steps: 10, sampler: ddjm, multipliers: [1, x]}\n",
      "x.yaml");
  config::Diagnostics diag;
  models::read_model_config(doc.root(diag).section("model"));
  try {
    diag.throw_if_any("x.yaml");
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    const std::string what = e.what();
    INFO(what);
    CHECK(what.find("model.encoder.citl.heads: must divide the width (30), got 8") !=
          std::string::npos);
    CHECK(what.find("model.encoder.citl.decoder_conv: must be 0 (none) or an odd kernel size, "
                    "got 4") != std::string::npos);
    CHECK(what.find("model.encoder.delta_interpolator.embedding_dim: must be even") !=
          std::string::npos);
    CHECK(what.find("model.head.condmdi.sample_steps: must not exceed diffusion_steps (10), "
                    "got 20") != std::string::npos);
    CHECK(what.find("model.head.condmdi.sampler: unknown sampler 'ddjm'") != std::string::npos);
    CHECK(what.find("model.head.condmdi.multipliers: expected a list of positive integers, got "
                    "'x'") != std::string::npos);
  }
  // Every new field survives the JSON round trip of checkpoints.
  auto c = sota_config("condmdi_ddpm");
  c.head.condmdi.multipliers = {1, 3, 2};
  c.encoder.citl.max_distance = 7;
  c.encoder.citl.decoder_conv = 5;
  c.encoder.delta_interpolator.table_size = 99;
  auto back = models::model_config_from_json(config::to_json(c), "json");
  CHECK(config::to_json(back) == config::to_json(c));
  CHECK(back.head.condmdi.multipliers == std::vector<int64_t>{1, 3, 2});
  CHECK(back.head.condmdi.sampler == "ddpm");
}

TEST_CASE("Δ-Interpolator and CITL learn: in-between L1 falls well below its start",
          "[sota][learning]") {
  const auto s = schema();
  auto poses = smooth_poses(6, 40, 21);
  for (const std::string system : {"delta", "citl"}) {
    INFO(system);
    torch::manual_seed(5);
    // Δ-Interpolator's uniform 5-frame schedule; CITL's random keyframes.
    auto batch = masked(poses, 5, system == "citl");
    torch::manual_seed(0);
    auto model = models::build_model(sota_config(system), s);
    const auto [first, last] = learn(model, poses, batch, 250, 3e-3, 5);
    INFO("L1 " << first << " -> " << last);
    CHECK(last * 5 <= first);
  }
}

TEST_CASE("CondMDI learns x0 and its samplers reproduce the conditioning keyposes",
          "[sota][learning]") {
  const auto s = schema();
  auto poses = smooth_poses(8, 32, 31);
  torch::manual_seed(6);
  auto batch = masked(poses, 4, true);  // random key frames, as CondMDI's training masks
  torch::manual_seed(0);
  auto model = models::build_model(sota_config("condmdi_ddim"), s);
  model->options.enforce_keyposes(false);  // measure the sampler itself
  double untrained = 0;
  {
    torch::NoGradGuard g;
    model->eval();
    untrained = key_error(model->forward(batch).p_pred, poses, batch);
    model->train();
  }
  torch::manual_seed(1);
  const auto [first, last] = learn(model, poses, batch, 600, 3e-3, 20);
  INFO("x0 L1 " << first << " -> " << last << "; untrained key error " << untrained);
  CHECK(last * 2.5 <= first);

  model->eval();
  torch::NoGradGuard g;
  auto head = std::dynamic_pointer_cast<models::CondMdiHeadImpl>(model->head);
  REQUIRE(head);
  for (const std::string sampler : {"ddim", "ddpm"}) {
    head->options.diffusion().sampler = sampler;
    head->options.diffusion().sample_steps = sampler == "ddim" ? 10 : 100;
    const auto start = std::chrono::steady_clock::now();
    auto pred = model->forward(batch).p_pred;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double error = key_error(pred, poses, batch);
    INFO(sampler << ": key error " << error << ", " << seconds / 8 << " s per sequence");
    // The documented tolerance (docs/baselines.md): mean |error| at key frames <= 0.15 in
    // normalised units (poses lie in [-1.2, 1.2]), and at most a quarter of the untrained one.
    CHECK(error <= 0.15);
    CHECK(error * 4 <= untrained);
  }
}

TEST_CASE("table_sota.yaml validates at both scales: four systems, three of them on LaFAN1",
          "[sota]") {
  const std::string path = testing::source_dir() + "/experiments/table_sota.yaml";
  for (const std::string scale : {"quick", "paper"}) {
    INFO(scale);
    const auto spec = train::read_experiment(path, {"scale=" + scale});
    REQUIRE(spec.runs.size() == 7);
    std::map<std::string, std::string> schedule, source, encoder;
    std::map<std::string, double> ratio;
    std::map<std::string, schedules::RandomGapOptions> random_gap;
    for (const auto& [variant, cfg] : spec.runs) {
      schedule[variant] = cfg.schedule.name;
      random_gap[variant] = cfg.schedule.random_gap;
      ratio[variant] = cfg.schedule.ratio;
      source[variant] = cfg.data.source;
      encoder[variant] = cfg.model.encoder.name;
    }
    // Each system's own schedule on the production-style data, the benchmark's on LaFAN1.
    CHECK(schedule["ais_bilstm"] == "dba");
    CHECK(schedule["delta_interpolator"] == "uniform");
    CHECK(schedule["citl"] == "random");
    CHECK(schedule["condmdi"] == "random");
    CHECK(encoder["condmdi"] == "identity");
    for (const std::string row : {"ais_bilstm", "delta_interpolator", "citl"}) {
      CHECK(source[row] == "generated");
      CHECK(source[row + "@lafan1"] == "files");
      // The paper's random keyposes, r = 0.8, on LaFAN1; CITL's direct synthesis also gets the
      // queries' layout in half its windows (issue 19).
      CHECK(schedule[row + "@lafan1"] == (row == "citl" ? "random_gap" : "random"));
      CHECK(ratio[row + "@lafan1"] == 0.8);
      CHECK(encoder[row + "@lafan1"] == encoder[row]);
    }
    const auto& gap = random_gap["citl@lafan1"];
    CHECK(gap.probability == 0.5);
    CHECK(gap.dense_context);
    CHECK(gap.truncate);
    CHECK(gap.weighting == "inverse");
    CHECK((gap.min_gap == 5 && gap.max_gap == 45));
    // Zero-V too: every learned model must beat holding the last keypose (issue 19).
    CHECK(spec.baselines == std::vector<std::string>{"zero_velocity", "slerp", "spline"});
  }
}

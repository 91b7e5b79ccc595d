// Models: one shared check for every registered head x encoder, head-specific properties,
// padding invariance, checkpoints, registries, and a small learning test.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "aislib/geometry/rotations.h"
#include "aislib/models/ais_head.h"
#include "aislib/models/bilstm_encoder.h"
#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/direct_head.h"
#include "aislib/models/registry.h"
#include "aislib/models/slerp_offset_head.h"
#include "aislib/models/threaded_gemm.h"
#include "aislib/models/transformer_encoder.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/masking.h"
#include "aislib/train/loss.h"
#include "model_checks.h"
#include "support.h"

using namespace aislib;
using models::ModelOutput;

namespace {

/// A tiny model: fast enough to run every check on every component.
config::ModelConfig tiny_config(const std::string& encoder, const std::string& head) {
  config::ModelConfig c;
  c.encoder.name = encoder;
  c.encoder.bilstm.hidden = 8;
  c.encoder.bilstm.layers = 2;
  c.encoder.transformer.width = 16;
  c.encoder.transformer.heads = 2;
  c.encoder.transformer.layers = 2;
  c.encoder.transformer.feedforward = 32;
  c.encoder.transformer.dropout = 0.0;
  c.head.name = head;
  c.head.mlp.depth = 2;
  c.head.mlp.width = 16;
  // The state-of-the-art baselines at toy sizes (tests/cpp/test_sota.cpp checks them further).
  c.encoder.delta_interpolator.width = 16;
  c.encoder.delta_interpolator.blocks = 2;
  c.encoder.delta_interpolator.heads = 2;
  c.encoder.delta_interpolator.dropout = 0.0;
  c.encoder.delta_interpolator.embedding_dim = 4;
  c.encoder.delta_interpolator.table_size = 8;
  c.encoder.citl.width = 16;
  c.encoder.citl.heads = 2;
  c.encoder.citl.encoder_layers = 1;
  c.encoder.citl.generator_layers = 1;
  c.encoder.citl.decoder_layers = 1;
  c.encoder.citl.feedforward = 32;
  c.encoder.citl.dropout = 0.0;
  c.encoder.citl.max_distance = 8;
  c.head.condmdi.width = 8;
  c.head.condmdi.multipliers = {1, 2};
  c.head.condmdi.groups = 4;
  c.head.condmdi.dropout = 0.0;
  c.head.condmdi.diffusion_steps = 20;
  c.head.condmdi.sample_steps = 3;
  c.rig.rotations = 1;
  c.rig.translations = 2;
  return c;
}

/// D = 12: one 6D rotation block (slots 0..5), then two translations.
rig::RigSchema tiny_schema() {
  return models::schema_from_config(tiny_config("bilstm", "ais").rig);
}

/// Valid 6D rotations in the rotation slots, values in [-1, 1] elsewhere.
torch::Tensor random_poses(int64_t b, int64_t n, const rig::RigSchema& schema) {
  auto p = torch::rand({b, n, schema.pose_dim()}) * 2 - 1;
  for (int offset : schema.rotation_offsets()) {
    auto q = geometry::quat_normalize(torch::randn({b, n, 4}));
    p.narrow(2, offset, 6).copy_(geometry::quat_to_sixd(q));
  }
  return p;
}

struct ModelExample {
  torch::Tensor poses;
  rig::MaskedBatch batch;
};

/// Three sequences of different lengths, keyposes every few frames.
ModelExample random_example(const rig::RigSchema& schema, int64_t n = 12) {
  ModelExample e;
  e.poses = random_poses(3, n, schema);
  auto keymask = torch::rand({3, n}) < 0.3;
  auto lengths = torch::tensor({n, n - 3, n - 5}, torch::kLong);
  e.batch = rig::make_masked_batch(e.poses, keymask, lengths);
  return e;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("aislib_test_models_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

std::vector<std::string> all_heads() { return models::head_registry().names(); }
std::vector<std::string> all_encoders() { return models::encoder_registry().names(); }

}  // namespace

TEST_CASE("registries list every built-in, case-insensitively, and reject duplicates", "[models]") {
  CHECK(all_heads() == std::vector<std::string>{"ais", "condmdi", "direct", "fixed_gate",
                                                "interp_offset", "interp_only", "linear6d_offset",
                                                "previous_offset", "slerp_offset"});
  CHECK(all_encoders() == std::vector<std::string>{"bilstm", "citl", "delta_interpolator",
                                                   "identity", "transformer"});
  CHECK(models::head_registry().contains("AIS"));
  CHECK_THROWS_WITH(models::head_registry().get("aiss"),
                    "unknown head 'aiss' (known: ais, condmdi, direct, fixed_gate, interp_offset, "
                    "interp_only, linear6d_offset, previous_offset, slerp_offset)");
  models::HeadRegistry local("head");
  local.add("Mine", "a test head", [](const models::HeadOptions& o) {
    return std::make_shared<models::DirectHeadImpl>(o);
  });
  CHECK_THROWS_WITH(local.add("mINE", "again", {}), "head 'mINE' is already registered");
  CHECK(local.names() == std::vector<std::string>{"mine"});
}

TEST_CASE("every head with every encoder: shape, finite, gradients, seed, save/load", "[models]") {
  const auto schema = tiny_schema();
  for (const auto& encoder : all_encoders()) {
    for (const auto& head : all_heads()) {
      INFO("encoder " << encoder << ", head " << head);
      const auto config = tiny_config(encoder, head);
      torch::manual_seed(11);
      auto ex = random_example(schema);
      testing::check_model_contract(config, schema, ex.batch, encoder + "_" + head);
    }
  }
}

TEST_CASE("alpha and beta lie in [0, 1]; at keyposes p_interp is the keypose whatever alpha",
          "[models]") {
  const auto schema = tiny_schema();
  torch::manual_seed(5);
  auto ex = random_example(schema);
  const auto keys = ex.batch.keymask.unsqueeze(2).expand_as(ex.batch.p_prev);
  for (const auto& head : all_heads()) {
    INFO("head " << head);
    auto model = models::build_model(tiny_config("bilstm", head), schema);
    // Push alpha to saturation both ways: the keypose must still come out exactly.
    for (double bias : {0.0, 30.0, -30.0}) {
      for (const auto& p : model->head->named_parameters()) {
        if (p.key().rfind("mlp_alpha.layers.1.bias", 0) == 0) {
          torch::NoGradGuard g;
          p.value().fill_(bias);
        }
      }
      auto out = model->forward(ex.batch);
      for (const auto* gate : {&out.alpha, &out.beta}) {
        if (!gate->defined()) continue;
        CHECK(gate->min().item<float>() >= 0);
        CHECK(gate->max().item<float>() <= 1);
      }
      if (out.alpha.defined()) {
        CHECK(torch::equal(out.p_interp.masked_select(keys), ex.batch.p_prev.masked_select(keys)));
      }
    }
  }
}

TEST_CASE("interp_only stays between p_prev and p_next", "[models]") {
  const auto schema = tiny_schema();
  torch::manual_seed(6);
  auto ex = random_example(schema);
  auto config = tiny_config("bilstm", "interp_only");
  config.enforce_keyposes = false;
  auto out = models::build_model(config, schema)->forward(ex.batch);
  // Real frames only: padding outputs are 0 by contract.
  const auto valid = ex.batch.valid.unsqueeze(2).expand_as(out.p_pred);
  auto lo = torch::minimum(ex.batch.p_prev, ex.batch.p_next).masked_select(valid);
  auto hi = torch::maximum(ex.batch.p_prev, ex.batch.p_next).masked_select(valid);
  auto pred = out.p_pred.masked_select(valid);
  CHECK((pred >= lo - 1e-6).all().item<bool>());
  CHECK((pred <= hi + 1e-6).all().item<bool>());
  CHECK(torch::equal(out.p_pred, out.p_interp));
  // It does move away from both ends (it is not a copy of either keypose).
  CHECK_FALSE(torch::allclose(out.p_pred, ex.batch.p_prev));
  CHECK_FALSE(torch::allclose(out.p_pred, ex.batch.p_next));
}

TEST_CASE("fixed_gate is the average of its two paths", "[models]") {
  const auto schema = tiny_schema();
  torch::manual_seed(7);
  auto ex = random_example(schema);
  auto config = tiny_config("bilstm", "fixed_gate");
  config.enforce_keyposes = false;
  auto out = models::build_model(config, schema)->forward(ex.batch);
  auto valid = ex.batch.valid.unsqueeze(2).expand_as(out.p_pred);
  auto average = 0.5 * out.p_interp + 0.5 * out.p_synth;
  CHECK(torch::allclose(out.p_pred, average, 0, 1e-7));
  CHECK(torch::allclose(out.beta.masked_select(valid),
                        torch::full({valid.sum().item<int64_t>()}, 0.5)));
  CHECK_FALSE(torch::allclose(out.p_pred, out.p_interp));  // the synthesis path does contribute
}

TEST_CASE("direct ignores p_prev and p_next", "[models]") {
  const auto schema = tiny_schema();
  torch::manual_seed(8);
  auto ex = random_example(schema);
  auto config = tiny_config("bilstm", "direct");
  config.enforce_keyposes = false;  // enforcement reads the keyposes from p_prev by design
  auto model = models::build_model(config, schema);
  auto before = model->forward(ex.batch).p_pred;
  auto changed = ex.batch;
  changed.p_prev = torch::randn_like(ex.batch.p_prev);
  changed.p_next = torch::randn_like(ex.batch.p_next);
  CHECK(torch::equal(model->forward(changed).p_pred, before));
  // Control: a head that reads them does change.
  auto lin = models::build_model(tiny_config("bilstm", "linear6d_offset"), schema);
  CHECK_FALSE(torch::equal(lin->forward(changed).p_pred, lin->forward(ex.batch).p_pred));
}

namespace {
/// 6D (first two columns) of the rotation by `angle` about the unit axis u (Rodrigues).
std::vector<double> rodrigues_sixd(const std::array<double, 3>& u, double angle) {
  const double c = std::cos(angle), s = std::sin(angle), k = 1 - c;
  const double x = u[0], y = u[1], z = u[2];
  // Columns of R = c I + s [u]x + k u u^T.
  return {c + k * x * x,      s * z + k * x * y, -s * y + k * x * z,
          -s * z + k * x * y, c + k * y * y,     s * x + k * y * z};
}
}  // namespace

TEST_CASE("slerp_offset with a zero offset reproduces quaternion SLERP of the keyposes",
          "[models]") {
  const auto schema = tiny_schema();  // rotation in slots 0..5, translations in 6..11
  const int64_t n = 9;
  // One sequence, keys at 0, 4, 8; each key rotates about the same axis by a different angle,
  // so SLERP at w is the rotation by the linearly interpolated angle.
  const std::array<double, 3> axis = {2 / 3.0, -1 / 3.0, 2 / 3.0};
  const std::vector<double> key_angles = {0.3, -1.1, 1.4};
  auto poses = torch::zeros({1, n, 12}, torch::kFloat32);
  torch::manual_seed(9);
  auto translations = torch::rand({3, 6}) * 4 - 2;
  for (int k = 0; k < 3; ++k) {
    auto sixd = rodrigues_sixd(axis, key_angles[k]);
    for (int i = 0; i < 6; ++i) poses[0][4 * k][i] = sixd[i];
    poses[0][4 * k].narrow(0, 6, 6).copy_(translations[k]);
  }
  auto keymask = rig::keymask_from_indices({0, 4, 8}, n).unsqueeze(0);
  auto batch = rig::make_masked_batch(poses, keymask, torch::tensor({n}, torch::kLong));

  auto config = tiny_config("bilstm", "slerp_offset");
  config.enforce_keyposes = false;
  auto model = models::build_model(config, schema);
  auto head = std::dynamic_pointer_cast<models::SlerpOffsetHeadImpl>(model->head);
  REQUIRE(head);
  models::zero_last_layer(head->mlp_offset);
  auto out = model->forward(batch);

  for (int64_t t = 0; t < n; ++t) {
    INFO("frame " << t);
    const int k = static_cast<int>(t / 4);
    const double w = (t % 4) / 4.0;
    const int k1 = std::min(k + 1, 2);
    const double angle = key_angles[k] + w * (key_angles[k1] - key_angles[k]);
    auto want = rodrigues_sixd(axis, angle);
    for (int i = 0; i < 6; ++i)
      CHECK(out.p_pred[0][t][i].item<double>() == Approx(want[i]).margin(1e-5));
    auto lin = translations[k] + w * (translations[k1] - translations[k]);
    CHECK(torch::allclose(out.p_pred[0][t].narrow(0, 6, 6), lin, 0, 1e-6));
  }
}

TEST_CASE("enforce_keyposes writes the input keyposes into every head's key frames", "[models]") {
  const auto schema = tiny_schema();
  torch::manual_seed(10);
  auto ex = random_example(schema);
  const auto keys = ex.batch.keymask.unsqueeze(2).expand_as(ex.poses);
  for (const auto& head : all_heads()) {
    INFO("head " << head);
    auto config = tiny_config("bilstm", head);
    config.enforce_keyposes = true;
    auto out = models::build_model(config, schema)->forward(ex.batch);
    CHECK(torch::equal(out.p_pred.masked_select(keys), ex.poses.masked_select(keys)));
    // Control: without it the key frames are predicted, except by interp_only, whose keyposes
    // are exact by construction (p_prev = p_next there).
    if (head == "interp_only") continue;
    config.enforce_keyposes = false;
    auto free = models::build_model(config, schema)->forward(ex.batch);
    CHECK_FALSE(torch::equal(free.p_pred.masked_select(keys), ex.poses.masked_select(keys)));
  }
}

TEST_CASE("a sequence predicts the same alone or padded beside a longer one", "[models]") {
  const auto schema = tiny_schema();
  torch::manual_seed(12);
  const int64_t short_len = 13, long_len = 29;
  auto short_poses = random_poses(1, short_len, schema);
  auto long_poses = random_poses(1, long_len, schema);
  auto short_keys = rig::keymask_from_indices({0, 4, 9, 12}, short_len).unsqueeze(0);
  auto long_keys = torch::rand({1, long_len}) < 0.3;

  auto alone = rig::make_masked_batch(short_poses, short_keys, torch::tensor({short_len}));
  // The short sequence second, padded with garbage that must not leak.
  auto padded_poses = torch::full({2, long_len, schema.pose_dim()}, 1e6f);
  padded_poses[0].copy_(long_poses[0]);
  padded_poses[1].narrow(0, 0, short_len).copy_(short_poses[0]);
  auto padded_keys = torch::zeros({2, long_len}, torch::kBool);
  padded_keys[0].copy_(long_keys[0]);
  padded_keys[1].narrow(0, 0, short_len).copy_(short_keys[0]);
  auto padded = rig::make_masked_batch(padded_poses, padded_keys,
                                       torch::tensor({long_len, short_len}, torch::kLong));

  std::vector<std::pair<std::string, std::string>> encoders = {
      {"bilstm", ""}, {"transformer", "sinusoidal"}, {"transformer", "learned"}};
  for (const auto& [encoder, positions] : encoders) {
    INFO("encoder " << encoder << " " << positions);
    auto config = tiny_config(encoder, "ais");
    if (!positions.empty()) config.encoder.transformer.positions = positions;
    config.encoder.bilstm.input_projection = 5;
    torch::manual_seed(1);
    auto model = models::build_model(config, schema);
    model->eval();
    torch::NoGradGuard g;
    auto a = model->forward(alone);
    auto p = model->forward(padded);
    CHECK((a.p_pred[0] - p.p_pred[1].narrow(0, 0, short_len)).abs().max().item<float>() <= 1e-6);
    CHECK((a.alpha[0] - p.alpha[1].narrow(0, 0, short_len)).abs().max().item<float>() <= 1e-6);
    CHECK(p.p_pred[1].narrow(0, short_len, long_len - short_len).abs().max().item<float>() == 0);
  }
}

TEST_CASE("the Bi-LSTM equals torch's packed bidirectional LSTM with the same weights",
          "[models]") {
  torch::manual_seed(14);
  // H = 16 and 24 (multiples of 8) take the panel kernels, 24 with an 8-wide last panel in the
  // backward product; H = 5 takes BLAS.
  const int64_t hidden = GENERATE(5, 16, 24);
  // 2 threads: the two directions run side by side.
  const int threads = GENERATE(1, 2);
  INFO("hidden " << hidden << ", threads " << threads);
  const ThreadsRestored restore_threads;
  torch::set_num_threads(threads);
  const int64_t in = 7, layers = 2;
  models::BiLstmEncoder ours(models::BiLstmEncoderOptions(in).hidden(hidden).layers(layers));
  torch::nn::LSTM reference(
      torch::nn::LSTMOptions(in, hidden).num_layers(layers).bidirectional(true).batch_first(true));
  {
    torch::NoGradGuard g;
    auto ref = reference->named_parameters();
    for (int64_t l = 0; l < layers; ++l) {
      for (const auto* dir : {"", "_reverse"}) {
        auto& list = std::string(dir).empty() ? ours->forward_lstm : ours->backward_lstm;
        auto mine = list[l]->named_parameters();
        for (const auto* w : {"weight_ih", "weight_hh", "bias_ih", "bias_hh"}) {
          mine[std::string(w) + "_l0"].copy_(ref[std::string(w) + "_l" + std::to_string(l) + dir]);
        }
      }
    }
  }
  // 5 sequences: one block of 4 batch rows and a remainder in the kernels; 13: a block of 8 (the
  // AVX-512 kernel's), one of 4 and a remainder.
  const int64_t batch = GENERATE(5, 13);
  INFO("batch " << batch);
  auto x = torch::randn({batch, 9, in});
  const std::vector<int64_t> all_lengths = {9, 4, 6, 9, 2, 9, 1, 7, 9, 3, 8, 9, 5};
  auto lengths = torch::tensor(
      std::vector<int64_t>(all_lengths.begin(), all_lengths.begin() + batch), torch::kLong);
  for (int64_t b = 0; b < batch; ++b) {
    const int64_t len = all_lengths[static_cast<size_t>(b)];
    if (len < 9) x[b].narrow(0, len, 9 - len).fill_(b % 2 ? 1e3 : -1e3);  // padding garbage
  }
  auto packed = torch::nn::utils::rnn::pack_padded_sequence(x, lengths, true, false);
  auto want = std::get<0>(torch::nn::utils::rnn::pad_packed_sequence(
      std::get<0>(reference->forward_with_packed_input(packed)), true, 0.0, 9));
  auto got = ours->forward(x, lengths);
  CHECK((got - want).abs().max().item<float>() <= 1e-6);
  // Batch 1 takes the matrix-vector path of the recurrence.
  for (int64_t b = 0; b < batch; ++b) {
    auto one = ours->forward(x.narrow(0, b, 1), lengths.narrow(0, b, 1));
    CHECK((one - want.narrow(0, b, 1)).abs().max().item<float>() <= 1e-6);
  }
  CHECK(
      models::reverse_within_lengths(models::reverse_within_lengths(x, lengths), lengths).equal(x));
}

TEST_CASE("a NaN in S0 reaches the Bi-LSTM's output instead of vanishing", "[models]") {
  // The trainer's NaN check sees the loss only: the hand-written cell must propagate NaN.
  const int64_t hidden = GENERATE(5, 16);
  INFO("hidden " << hidden);
  torch::manual_seed(3);
  models::BiLstmEncoder encoder(models::BiLstmEncoderOptions(4).hidden(hidden).layers(1));
  torch::NoGradGuard no_grad;
  auto x = torch::randn({2, 6, 4});
  auto lengths = torch::tensor({6, 6}, torch::kLong);
  CHECK(torch::isfinite(encoder->forward(x, lengths)).all().item<bool>());
  x[0][2][1] = std::numeric_limits<float>::quiet_NaN();
  auto y = encoder->forward(x, lengths);
  CHECK(torch::isnan(y[0]).any().item<bool>());
  CHECK(torch::isfinite(y[1]).all().item<bool>());  // the other sequence is untouched
}

TEST_CASE("threaded GEMMs and linear equal torch's, forward and backward, on 1 and 2 threads",
          "[models]") {
  const int threads = GENERATE(1, 2);
  INFO("threads " << threads);
  const ThreadsRestored restore_threads;
  torch::set_num_threads(threads);
  torch::manual_seed(21);
  // 203 rows: not a multiple of the split's row alignment; 6.1M multiply-adds: split on 2 threads.
  auto a = torch::randn({203, 300}), b = torch::randn({300, 100}), bias = torch::randn({100});
  CHECK(torch::allclose(models::threaded_mm(a, b), torch::mm(a, b), 1e-5, 1e-4));
  CHECK(torch::allclose(models::threaded_mm(a, b, bias), torch::addmm(bias, a, b), 1e-5, 1e-4));
  CHECK(torch::allclose(models::threaded_mm(a.t().contiguous().t(), b), torch::mm(a, b), 1e-5,
                        1e-4));  // a transposed view
  auto x0 = torch::randn({7, 29, 300}), w0 = torch::randn({100, 300}) * 0.05;
  auto dy = torch::randn({7, 29, 100});
  auto grads = [&](bool ours, bool with_bias) {
    auto x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true);
    auto bb = bias.clone().requires_grad_(true);
    torch::Tensor bias_arg = with_bias ? bb : torch::Tensor();
    auto y = ours ? models::linear(x, w, bias_arg) : torch::nn::functional::linear(x, w, bias_arg);
    (y * dy).sum().backward();
    return std::vector<torch::Tensor>{y.detach(), x.grad(), w.grad(),
                                      with_bias ? bb.grad() : torch::zeros({1})};
  };
  for (const bool with_bias : {true, false}) {
    const auto want = grads(false, with_bias), got = grads(true, with_bias);
    for (size_t i = 0; i < want.size(); ++i) {
      INFO("bias " << with_bias << ", tensor " << i << " (output, dx, dw, db)");
      CHECK(torch::allclose(got[i], want[i], 1e-5, 1e-4));
    }
  }
}

TEST_CASE("the Bi-LSTM's hand-written backward equals autograd through torch's LSTM", "[models]") {
  // Reference: each layer as two torch::nn::LSTM calls (the second on the sequences reversed
  // within their lengths), differentiated by autograd.
  torch::manual_seed(15);
  const int64_t hidden = GENERATE(5, 16, 24);  // 16, 24: the panel kernels (24: an 8-wide panel)
  const int64_t in = 6, layers = 2;
  models::BiLstmEncoder ours(models::BiLstmEncoderOptions(in).hidden(hidden).layers(layers));
  auto lengths_all = torch::tensor({8, 3, 6, 8, 5, 8, 2, 7, 8, 4, 8, 1, 6}, torch::kLong);
  auto x_all = torch::randn({13, 8, in});
  x_all[1].narrow(0, 3, 5).fill_(1e3);  // padding garbage must not reach any gradient
  auto weight_all = torch::randn({13, 8, 2 * hidden});
  // Batch 1 (the second sequence, the padded one) takes the matrix-vector path; batch 5, one
  // block of 4 rows and a remainder in the kernels; batch 13, a block of 8 (the AVX-512
  // kernel's), one of 4 and a remainder.
  const int64_t batch = GENERATE(13, 5, 1), first = batch == 1 ? 1 : 0;
  const int threads = GENERATE(1, 2);  // 2: the two directions side by side
  INFO("hidden " << hidden << ", batch " << batch << ", threads " << threads);
  const ThreadsRestored restore_threads;
  torch::set_num_threads(threads);
  auto lengths = lengths_all.narrow(0, first, batch);
  auto x0 = x_all.narrow(0, first, batch).contiguous();
  auto weight = weight_all.narrow(0, first, batch);
  auto valid = (torch::arange(8).unsqueeze(0) < lengths.unsqueeze(1)).unsqueeze(2);
  auto run = [&](bool reference) {
    ours->zero_grad();
    auto x = x0.clone().requires_grad_(true);
    torch::Tensor h;
    if (reference) {
      h = x;
      for (int64_t l = 0; l < layers; ++l) {
        auto fw = std::get<0>(ours->forward_lstm[l]->as<torch::nn::LSTM>()->forward(h));
        auto bw = std::get<0>(ours->backward_lstm[l]->as<torch::nn::LSTM>()->forward(
            models::reverse_within_lengths(h, lengths)));
        h = torch::cat({fw, models::reverse_within_lengths(bw, lengths)}, 2);
      }
      h = torch::where(valid, h, torch::zeros_like(h));
    } else {
      h = ours->forward(x, lengths);
    }
    (h * weight).sum().backward();
    std::vector<torch::Tensor> grads = {h.detach(), x.grad().clone()};
    for (const auto& p : ours->parameters()) grads.push_back(p.grad().clone());
    return grads;
  };
  const auto want = run(true);
  const auto got = run(false);
  REQUIRE(got.size() == want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    INFO("tensor " << i << " (0: output, 1: input grad, then parameter grads)");
    CHECK((got[i] - want[i]).abs().max().item<float>() <= 1e-5);
  }
  CHECK(got[1][1 - first].narrow(0, 3, 5).abs().max().item<float>() == 0.0f);
}

TEST_CASE("encoders pass their shape checks and the transformer refuses over-long sequences",
          "[models]") {
  const auto schema = tiny_schema();
  auto config = tiny_config("transformer", "ais");
  config.encoder.transformer.positions = "learned";
  config.encoder.transformer.max_length = 10;
  auto model = models::build_model(config, schema);
  torch::manual_seed(2);
  auto ex = random_example(schema, 12);
  CHECK_THROWS_WITH(model->forward(ex.batch),
                    "TransformerEncoder: sequence of 12 frames exceeds max_length 10");
  auto wrong = ex.batch;
  wrong.p_prev = wrong.p_prev.narrow(2, 0, 11);
  CHECK_THROWS_WITH(models::build_model(tiny_config("bilstm", "ais"), schema)->forward(wrong),
                    "model input p_prev: expected shape [3, 12, 12], got [3, 12, 11]");
}

TEST_CASE("sinusoidal positions follow the formula", "[models]") {
  auto pe = models::sinusoidal_positions(5, 6);
  for (int t = 0; t < 5; ++t) {
    for (int i = 0; i < 3; ++i) {
      const double f = std::pow(10000.0, -2.0 * i / 6);
      CHECK(pe[t][2 * i].item<double>() == Approx(std::sin(t * f)).margin(1e-6));
      CHECK(pe[t][2 * i + 1].item<double>() == Approx(std::cos(t * f)).margin(1e-6));
    }
  }
}

TEST_CASE("checkpoints: normaliser, metadata, mismatched shapes, corruption", "[models]") {
  const auto schema = tiny_schema();
  auto config = tiny_config("bilstm", "ais");
  torch::manual_seed(4);
  auto model = models::build_model(config, schema);
  auto norm = rig::Normalizer::fit({random_poses(1, 20, schema)[0] * 3}, schema);
  const auto path = temp_path("full.ckpt");
  models::save_checkpoint(path, *model, config, schema, &norm, {{"step", 42}});
  for (const auto& entry :
       std::filesystem::directory_iterator(std::filesystem::path(path).parent_path())) {
    CHECK(entry.path().string().find(path + ".tmp") == std::string::npos);  // atomic: no leftovers
  }

  auto ck = models::load_checkpoint(path);
  CHECK(ck.schema == schema);
  CHECK(config::to_json(ck.config) == config::to_json(config));
  REQUIRE(ck.normalizer.has_value());
  CHECK(torch::equal(ck.normalizer->mean(), norm.mean()));
  CHECK(torch::equal(ck.normalizer->scale(), norm.scale()));
  CHECK(ck.metadata["step"] == 42);

  SECTION("another shape fails naming the first mismatched parameter and both shapes") {
    auto bigger = config;
    bigger.encoder.bilstm.hidden = 16;
    auto other = models::build_model(bigger, schema);
    CHECK_THROWS_WITH(models::load_weights(path, *other),
                      "checkpoint " + path +
                          ": parameter 'encoder.forward_lstm.0.weight_ih_l0' has shape [32, 13] "
                          "in the checkpoint but [64, 13] in the model");
    auto deeper = config;
    deeper.head.mlp.depth = 3;
    auto other2 = models::build_model(deeper, schema);
    CHECK_THROWS_WITH(models::load_weights(path, *other2),
                      Catch::Contains("parameter 'head.mlp_alpha.layers.1.weight' has shape [12, "
                                      "16] in the checkpoint but [16, 16] in the model"));
  }
  SECTION("a model that does not match its config is refused at save") {
    auto bigger = config;
    bigger.encoder.bilstm.hidden = 16;
    CHECK_THROWS_WITH(
        models::save_checkpoint(temp_path("bad.ckpt"), *model, bigger, schema),
        Catch::Contains("does not match its config (at 'encoder.forward_lstm.0.weight_ih_l0')"));
  }
  SECTION("a flipped byte fails the checksum, naming the file") {
    std::string bytes;
    {
      std::ifstream in(path, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    bytes[bytes.size() / 2] ^= 0x20;
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      "checkpoint " + path + ": checksum mismatch: the file is corrupt");
  }
  SECTION("a truncated file fails naming the file") {
    const auto size = std::filesystem::file_size(path);
    std::filesystem::resize_file(path, size - 100);
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      "checkpoint " + path + ": truncated: expected " + std::to_string(size) +
                          " bytes, found " + std::to_string(size - 100));
    std::filesystem::resize_file(path, 10);
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      "checkpoint " + path + ": truncated (10 bytes)");
  }
  SECTION("a file that is not a checkpoint") {
    std::ofstream(path, std::ios::trunc)
        << "model: {head: {name: ais}}\n# some yaml, not a checkpoint";
    CHECK_THROWS_WITH(models::load_checkpoint(path),
                      "checkpoint " + path + ": not an aislib checkpoint (bad magic)");
  }
  std::filesystem::remove(path);
  CHECK_THROWS_WITH(models::load_checkpoint(path), "cannot open checkpoint " + path);
}

TEST_CASE("saving a checkpoint leaves the global random stream untouched", "[models]") {
  const auto schema = tiny_schema();
  auto config = tiny_config("bilstm", "ais");
  auto model = models::build_model(config, schema);
  torch::manual_seed(21);
  auto expected = torch::rand({4});
  torch::manual_seed(21);
  const auto path = temp_path("rng.ckpt");
  models::save_checkpoint(path, *model, config, schema);
  std::filesystem::remove(path);
  CHECK(torch::equal(torch::rand({4}), expected));
}

TEST_CASE("summary lists every submodule with its parameter count", "[models]") {
  const auto schema = tiny_schema();
  auto model = models::build_model(tiny_config("bilstm", "ais"), schema);
  const auto text = models::summarize(*model);
  // LSTM, 2 layers, 8 per direction, input 13: per direction 4*8*(13+8) + 2*4*8 = 736 (layer 0)
  // and 4*8*(16+8) + 64 = 832 (layer 1).
  const int64_t lstm = 2 * 736 + 2 * 832;
  // MLP 16 -> 16 -> 12: 16*16+16 + 16*12+12 = 476, three of them.
  CHECK(models::count_parameters(*model->encoder) == lstm);
  CHECK(models::count_parameters(*model->head) == 3 * 476);
  CHECK_THAT(text, Catch::Contains("Model(encoder=bilstm, head=ais, enforce_keyposes=true)"));
  CHECK_THAT(text, Catch::Contains("AisHead(H=16, D=12 with 1 6D blocks, mlp: depth=2, width=16"));
  CHECK_THAT(text, Catch::Matches("(.|\n)*\nencoder +3,136\n  forward_lstm.0 +736\n  "
                                  "forward_lstm.1 +832\n  backward_lstm.0 +736\n(.|\n)*"));
  CHECK_THAT(text, Catch::Matches(
                       "(.|\n)*\n  mlp_beta +476\n    layers.0 +272\n    layers.1 +204\n(.|\n)*"));
  CHECK_THAT(text, Catch::Matches("(.|\n)*\ntotal +4,564\n"));
}

TEST_CASE("to_valid_rotations orthonormalises 6D blocks only", "[models]") {
  const auto schema = tiny_schema();
  auto layout = models::PoseLayout::from_schema(schema);
  torch::manual_seed(13);
  auto p = torch::randn({5, 12});
  auto v = models::to_valid_rotations(p, layout);
  CHECK(torch::equal(v.narrow(1, 6, 6), p.narrow(1, 6, 6)));
  auto a = v.narrow(1, 0, 3), b = v.narrow(1, 3, 3);
  CHECK(torch::allclose(a.norm(2, 1), torch::ones({5}), 0, 1e-5));
  CHECK(torch::allclose(b.norm(2, 1), torch::ones({5}), 0, 1e-5));
  CHECK(torch::allclose((a * b).sum(1), torch::zeros({5}), 0, 1e-5));
  // Gram-Schmidt keeps the direction of the first column.
  CHECK(torch::allclose(a, p.narrow(1, 0, 3) / p.narrow(1, 0, 3).norm(2, 1, true), 0, 1e-5));
}

namespace {
/// The learning test's data: four sequences of 32 frames, D = 12 (one 6D rotation about z, two
/// translations). Between keyposes every value follows a slow-in ease e(w) = w^3 of the key
/// values (angles for the rotation), so it stays between the surrounding keyposes (reachable by
/// interp_only) but is far from both linear interpolation and the keyposes themselves.
ModelExample learning_example() {
  const int64_t b = 4, n = 32;
  const std::vector<std::vector<int64_t>> keys = {
      {0, 8, 16, 24, 31}, {0, 6, 12, 18, 24, 31}, {0, 5, 13, 20, 31}, {0, 10, 20, 31}};
  torch::manual_seed(100);
  auto poses = torch::zeros({b, n, 12});
  auto keymask = torch::zeros({b, n}, torch::kBool);
  for (int64_t s = 0; s < b; ++s) {
    const auto& k = keys[s];
    auto angles = torch::rand({static_cast<int64_t>(k.size())}) * 1.3 + 0.1;  // [0.1, 1.4]
    auto trans = torch::rand({static_cast<int64_t>(k.size()), 6}) * 2 - 1;
    for (size_t i = 0; i + 1 < k.size(); ++i) {
      for (int64_t t = k[i]; t <= k[i + 1]; ++t) {
        const double w = double(t - k[i]) / double(k[i + 1] - k[i]);
        const double e = w * w * w;
        const double a0 = angles[i].item<double>(), a1 = angles[i + 1].item<double>();
        const double th = a0 + e * (a1 - a0);
        const std::vector<double> sixd = {std::cos(th),  std::sin(th), 0,
                                          -std::sin(th), std::cos(th), 0};
        for (int j = 0; j < 6; ++j) poses[s][t][j] = sixd[j];
        poses[s][t].narrow(0, 6, 6).copy_(trans[i] + e * (trans[i + 1] - trans[i]));
      }
    }
    for (int64_t t : k) keymask[s][t] = true;
  }
  return {poses, rig::make_masked_batch(poses, keymask, torch::full({b}, n, torch::kLong))};
}
}  // namespace

TEST_CASE("every head learns: loss drops 10x within a few hundred Adam steps",
          "[models][learning]") {
  const auto ex = learning_example();
  const auto schema = tiny_schema();
  const auto frames =
      train::loss_frame_mask(ex.batch.valid, ex.batch.keymask, train::LossFrames::kNonKeyposes);
  for (const auto& head : all_heads()) {
    // The diffusion head learns x0 from noised targets (forward_train), not through its sampler:
    // test_sota.cpp has its learning test.
    if (head == "condmdi") continue;
    INFO("head " << head);
    auto config = tiny_config("bilstm", head);
    config.encoder.bilstm.hidden = 32;
    config.encoder.bilstm.layers = 1;
    config.head.mlp.width = 32;
    torch::manual_seed(0);
    auto model = models::build_model(config, schema);
    torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(2e-2));
    double initial = 0, final_loss = 0;
    int steps = 0;
    for (int step = 0; step < 400; ++step, ++steps) {
      auto loss = train::frame_l1(model->forward(ex.batch).p_pred, ex.poses, frames);
      if (step == 0) initial = loss.item<double>();
      final_loss = loss.item<double>();
      if (final_loss * 10 <= initial) break;
      adam.zero_grad();
      loss.backward();
      adam.step();
    }
    INFO(head << ": L1 " << initial << " -> " << final_loss << " after " << steps << " steps");
    CHECK(final_loss * 10 <= initial);
  }
}

TEST_CASE("AIS-BiLSTM also learns under the uncertainty-weighted loss, sigma without decay",
          "[models][learning]") {
  const auto ex = learning_example();
  const auto schema = tiny_schema();
  auto config = tiny_config("bilstm", "ais");
  config.encoder.bilstm.hidden = 32;
  config.encoder.bilstm.layers = 1;
  config.head.mlp.width = 32;
  torch::manual_seed(0);
  auto model = models::build_model(config, schema);
  train::PoseLoss loss(train::PoseLossOptions(schema.pose_dim()));
  // Two groups: weight decay on the network, none on sigma.
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(model->parameters(), std::make_unique<torch::optim::AdamOptions>(
                                               torch::optim::AdamOptions(1e-2).weight_decay(1e-4)));
  groups.emplace_back(
      loss->sigma_parameters(),
      std::make_unique<torch::optim::AdamOptions>(torch::optim::AdamOptions(1e-2).weight_decay(0)));
  torch::optim::Adam adam(std::move(groups));
  const auto frames =
      train::loss_frame_mask(ex.batch.valid, ex.batch.keymask, train::LossFrames::kNonKeyposes);
  double initial = 0, final_l1 = 0;
  for (int step = 0; step < 300; ++step) {
    auto pred = model->forward(ex.batch).p_pred;
    const double l1 = train::frame_l1(pred, ex.poses, frames).item<double>();
    if (step == 0) initial = l1;
    final_l1 = l1;
    if (l1 * 10 <= initial) break;
    auto l = loss->forward(pred, ex.poses, ex.batch.valid, ex.batch.keymask);
    adam.zero_grad();
    l.backward();
    adam.step();
  }
  INFO("L1 " << initial << " -> " << final_l1);
  CHECK(final_l1 * 10 <= initial);
  CHECK_FALSE(torch::equal(loss->sigma, torch::ones({schema.pose_dim()})));  // sigma moved
}

TEST_CASE("the AIS head's fused blend follows the paper's equations, forward and backward",
          "[models]") {
  // Reference: the equations in double through autograd, from the head's own MLP outputs.
  const auto schema = tiny_schema();
  torch::manual_seed(11);
  auto ex = random_example(schema, 40);
  const int64_t hidden = 24;
  models::AisHead head(
      models::HeadOptions(hidden, models::PoseLayout::from_schema(schema)).mlp_width(32));
  const ThreadsRestored restore_threads;
  for (int threads : {1, 2}) {
    at::set_num_threads(threads);
    // 0: a loss on p_pred only (the training case); 1: on p_pred and beta (the other outputs'
    // gradients undefined); 2: on every output, with gradients into the keyposes.
    for (int mode : {0, 1, 2}) {
      const bool all_outputs = mode == 2;
      INFO("threads " << threads << ", mode " << mode);
      auto batch = ex.batch;
      batch.p_prev = batch.p_prev.clone().requires_grad_(all_outputs);
      batch.p_next = batch.p_next.clone().requires_grad_(all_outputs);
      auto h = torch::randn({3, 40, hidden}, torch::requires_grad());
      const auto weights = torch::randn({4, 3, 40, schema.pose_dim()});
      auto out = head->forward(h, batch);
      auto loss = (out.p_pred * weights[0]).sum();
      if (all_outputs) {
        loss = loss + (out.alpha * weights[1]).sum() + (out.p_interp * weights[2]).sum() +
               (out.beta * weights[3]).sum();
      }
      if (mode == 1) loss = loss + (out.beta * weights[3]).sum();
      const auto inputs = all_outputs ? std::vector<torch::Tensor>{h, batch.p_prev, batch.p_next}
                                      : std::vector<torch::Tensor>{h};
      const auto grads = torch::autograd::grad({loss}, inputs);

      auto hd = h.detach().to(torch::kDouble).requires_grad_(true);
      auto pp = batch.p_prev.detach().to(torch::kDouble).requires_grad_(all_outputs);
      auto pn = batch.p_next.detach().to(torch::kDouble).requires_grad_(all_outputs);
      head->to(torch::kDouble);
      const auto alpha = torch::sigmoid(head->mlp_alpha->forward(hd));
      const auto p_synth = head->mlp_synth->forward(hd);
      const auto beta = torch::sigmoid(head->mlp_beta->forward(hd));
      const auto p_interp = (1 - alpha) * pp + alpha * pn;
      const auto p_pred = (1 - beta) * p_interp + beta * p_synth;
      const auto wd = weights.to(torch::kDouble);
      auto ref_loss = (p_pred * wd[0]).sum();
      if (all_outputs) {
        ref_loss =
            ref_loss + (alpha * wd[1]).sum() + (p_interp * wd[2]).sum() + (beta * wd[3]).sum();
      }
      if (mode == 1) ref_loss = ref_loss + (beta * wd[3]).sum();
      const auto ref_inputs =
          all_outputs ? std::vector<torch::Tensor>{hd, pp, pn} : std::vector<torch::Tensor>{hd};
      const auto ref_grads = torch::autograd::grad({ref_loss}, ref_inputs);
      head->to(torch::kFloat);

      auto close = [](const torch::Tensor& a, const torch::Tensor& b, double tol) {
        return (a.to(torch::kDouble) - b).abs().max().item<double>() < tol;
      };
      CHECK(close(out.alpha, alpha, 1e-6));
      CHECK(close(out.beta, beta, 1e-6));
      CHECK(close(out.p_interp, p_interp, 1e-5));
      CHECK(close(out.p_pred, p_pred, 1e-5));
      CHECK(close(out.p_synth, p_synth, 1e-5));
      for (size_t i = 0; i < grads.size(); ++i) {
        INFO("gradient of input " << i);
        CHECK(close(grads[i], ref_grads[i], 1e-4));
      }
    }
  }
}

TEST_CASE("interpolated slots are exactly the keyposes' interpolation and invisible to the rest",
          "[models]") {
  const auto schema = tiny_schema();  // the 6D block 0..5, then two translations 6..8 and 9..11
  const std::vector<int64_t> slots{0, 1, 2, 3, 4, 5, 10};
  std::vector<int64_t> rest;
  for (int64_t d = 0; d < schema.pose_dim(); ++d) {
    if (std::find(slots.begin(), slots.end(), d) == slots.end()) rest.push_back(d);
  }
  const auto routed = torch::tensor(slots), others = torch::tensor(rest);
  for (const auto& encoder : all_encoders()) {
    for (const auto& head : all_heads()) {
      INFO("encoder " << encoder << ", head " << head);
      const auto config = tiny_config(encoder, head);
      torch::manual_seed(23);
      auto ex = random_example(schema, 16);
      torch::manual_seed(24);
      auto plain = models::build_model(config, schema);
      torch::manual_seed(24);
      auto model = models::build_model(config, schema);
      plain->eval();
      model->eval();
      model->options.interpolated(slots);
      torch::NoGradGuard no_grad;
      const auto& b = ex.batch;
      auto out = model->forward(b).p_pred;
      // p_prev + w (p_next - p_prev) on the routed slots, 0 on padding, bit for bit.
      auto pp = b.p_prev.index_select(2, routed), pn = b.p_next.index_select(2, routed);
      auto expected = pp + b.w.unsqueeze(2) * (pn - pp);
      expected = torch::where(b.valid.unsqueeze(2), expected, torch::zeros_like(expected));
      CHECK(torch::equal(out.index_select(2, routed), expected));
      // The routed controllers moving wildly changes nothing else...
      auto wild = ex.poses.clone();
      wild.index_copy_(2, routed, 100 * torch::randn({3, 16, 7}));
      const auto moved = rig::make_masked_batch(wild, b.keymask, b.lengths);
      auto out_moved = model->forward(moved).p_pred;
      CHECK(torch::equal(out_moved.index_select(2, others), out.index_select(2, others)));
      // ...and no routing is the model build_model makes without statistics.
      model->options.interpolated({});
      CHECK(torch::equal(model->forward(b).p_pred, plain->forward(b).p_pred));
    }
  }
}

TEST_CASE("interpolated slots come from the normaliser and travel in checkpoints", "[models]") {
  const auto schema = tiny_schema();
  const auto config = tiny_config("bilstm", "ais");
  auto poses = random_poses(1, 40, schema)[0];
  // No constant slot: build_model with the statistics is the model without them.
  const auto moving = rig::Normalizer::fit({poses}, schema);
  REQUIRE(moving.constant_slots().empty());
  CHECK(models::build_model(config, schema, &moving)->options.interpolated().empty());
  poses.narrow(1, 9, 3).fill_(0.5);  // trans1 constant
  const auto norm = rig::Normalizer::fit({poses}, schema);
  REQUIRE(norm.constant_slots() == std::vector<int64_t>{9, 10, 11});
  torch::manual_seed(8);
  auto model = models::build_model(config, schema, &norm);
  CHECK(model->options.interpolated() == norm.constant_slots());
  const auto path = temp_path("interpolated.ckpt");
  models::save_checkpoint(path, *model, config, schema, &norm);
  auto loaded = models::load_checkpoint(path);
  CHECK(loaded.model->options.interpolated() == norm.constant_slots());
  CHECK(loaded.normalizer->constant_slots() == norm.constant_slots());
  torch::manual_seed(9);
  auto ex = random_example(schema);
  model->eval();
  torch::NoGradGuard no_grad;
  CHECK(torch::equal(loaded.model->forward(ex.batch).p_pred, model->forward(ex.batch).p_pred));
  // A model without routed slots writes the header it always did.
  auto unrouted = models::build_model(config, schema);
  models::save_checkpoint(path, *unrouted, config, schema, &moving);
  CHECK_FALSE(models::read_checkpoint_header(path).contains("interpolated"));
  CHECK(models::load_checkpoint(path).model->options.interpolated().empty());
  // Slots out of range or out of order are refused at the forward.
  model->options.interpolated({3, 2});
  CHECK_THROWS_WITH(model->forward(ex.batch),
                    Catch::Contains("interpolated slots must be increasing slots of [0, 12)"));
  model->options.interpolated({12});
  CHECK_THROWS_WITH(model->forward(ex.batch), Catch::Contains("got 12 at 0"));
  std::filesystem::remove(path);
}

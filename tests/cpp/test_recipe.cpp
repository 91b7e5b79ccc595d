// The LaFAN1 recipe's ingredients: left/right mirroring, the benchmark's transition layout as a
// training schedule, the forward-kinematics position loss, time features and the AIS head's
// interpolation prior. Small data, no wall clock.
#include <cmath>
#include <map>

#include "aislib/data/dataset.h"
#include "aislib/eval/baselines.h"
#include "aislib/eval/lafan1.h"
#include "aislib/io/bvh.h"
#include "aislib/models/builder.h"
#include "aislib/models/model.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/facing.h"
#include "aislib/rig/masking.h"
#include "aislib/rig/mirror.h"
#include "aislib/schedules/random_gap.h"
#include "aislib/schedules/registry.h"
#include "aislib/schedules/transition.h"
#include "aislib/train/fk_loss.h"
#include "aislib/train/pipeline.h"
#include "support.h"

using namespace aislib;

namespace {

/// The first `frames` frames of a real LaFAN1 clip, as a rig clip.
rig::Clip lafan1_clip(int frames, const std::string& name = "ground1_subject5") {
  auto bvh = io::read_bvh(testing::data_dir() + "/lafan1/" + name + ".bvh");
  bvh.motion.resize(static_cast<size_t>(frames) * bvh.num_channels());
  bvh.num_frames = frames;
  return rig::clip_from_bvh(bvh, name);
}

/// A tiny Bi-LSTM + AIS head with the interpolation prior.
config::ModelConfig prior_config() {
  config::ModelConfig c;
  c.encoder.bilstm.hidden = 8;
  c.encoder.bilstm.layers = 1;
  c.head.mlp.width = 8;
  c.head.interpolation_prior = true;
  return c;
}

rig::RigSchema rotation_and_translation() {
  return rig::RigSchema({{"j", {{"rotate", rig::AttributeKind::kRotation}}},
                         {"t", {{"translate", rig::AttributeKind::kTranslation}}}});
}

/// poses [2, 12, D] with keyposes 0, 5 and 11.
rig::MaskedBatch three_keyposes(const torch::Tensor& poses) {
  auto keymask = rig::keymask_from_indices({0, 5, 11}, 12).unsqueeze(0).repeat({2, 1});
  return rig::make_masked_batch(poses, keymask, torch::tensor({12, 12}, torch::kLong));
}

int64_t joint_index(const rig::Skeleton& sk, const std::string& name) {
  return std::find(sk.joint_names.begin(), sk.joint_names.end(), name) - sk.joint_names.begin();
}

}  // namespace

TEST_CASE("mirror partners pair left and right joints by name", "[recipe]") {
  const std::vector<std::string> names = {"Hips",   "LeftUpLeg", "RightUpLeg", "Spine",
                                          "hand.L", "hand.R",    "Tail"};
  CHECK(rig::mirror_partners(names) == std::vector<int64_t>{0, 2, 1, 3, 5, 4, 6});
}

TEST_CASE("mirroring twice gives the clip back", "[recipe]") {
  const auto clip = lafan1_clip(40);
  const auto once = rig::mirror_clip(clip);
  const auto twice = rig::mirror_clip(once);
  CHECK(once.name == "ground1_subject5_mirror");
  CHECK((once.pose - clip.pose).abs().max().item<double>() > 0.1);  // it did change
  CHECK(torch::allclose(twice.pose, clip.pose, 0, 1e-5));
  CHECK(torch::allclose(twice.skeleton->offsets, clip.skeleton->offsets, 0, 1e-12));
}

TEST_CASE("a mirrored pose's FK is the reflected FK with left and right exchanged", "[recipe]") {
  const auto clip = lafan1_clip(30);
  // LaFAN1's joints are left/right along their local z axis (LeftUpLeg's offset has z = +10.5).
  const auto partners = rig::mirror_partners(clip.skeleton->joint_names);
  const auto [axis, mismatch] = rig::mirror_local_axis(*clip.skeleton, partners);
  CHECK(axis == 2);
  CHECK(mismatch < 0.01);
  for (const std::string world : {"x", "z"}) {
    rig::MirrorOptions options;
    options.world_axis = world;
    const auto mirrored = rig::mirror_clip(clip, options);
    const auto fk = rig::joint_positions(clip);  // [N, J, 3], quaternion FK
    const auto fk_mirror = rig::joint_positions(mirrored);
    auto reflected = fk.index_select(1, torch::tensor(partners, torch::kLong)).clone();
    const int w = world == "x" ? 0 : 2;
    reflected.select(2, w).neg_();
    INFO("world axis " << world << ": max |FK(mirror) - W FK| = "
                       << (fk_mirror - reflected).abs().max().item<double>() << " cm");
    CHECK(torch::allclose(fk_mirror, reflected, 0, 1e-3));
  }
  // The left foot of the mirror is where the reflected right foot was.
  const auto& sk = *clip.skeleton;
  CHECK(partners[joint_index(sk, "LeftFoot")] == joint_index(sk, "RightFoot"));
}

TEST_CASE("mirroring needs a skeleton and left/right names", "[recipe]") {
  rig::Clip no_skeleton;
  no_skeleton.name = "curves";
  CHECK_THROWS_WITH(rig::mirror_clip(no_skeleton), Catch::Contains("needs a skeleton"));
  auto clip = lafan1_clip(5);
  for (auto& n : clip.skeleton->joint_names)
    n = "j" + n.substr(n.size() - 2);  // no Left/Right left
  CHECK_THROWS_WITH(rig::mirror_clip(clip), Catch::Contains("no joint has a left/right partner"));
}

TEST_CASE("transition keys follow the benchmark's layout", "[recipe]") {
  schedules::TransitionOptions o;  // context 10, gaps 5..45
  schedules::Rng rng(3);
  std::map<int64_t, int> seen;
  for (int i = 0; i < 2000; ++i) {
    const auto keys = schedules::transition_keys(65, o, rng);
    REQUIRE(keys.size() == 11);
    for (int64_t t = 0; t < 10; ++t) CHECK(keys[t] == t);
    const int64_t n = keys.back() - 10;
    CHECK(n >= 5);
    CHECK(n <= 45);
    ++seen[n];
  }
  CHECK(seen.size() == 41);  // every gap occurs
  // A 30-frame sequence holds gaps up to 30 - 10 - 1 = 19 only.
  for (int i = 0; i < 200; ++i) CHECK(schedules::transition_keys(30, o, rng).back() <= 29);
  CHECK_THROWS_WITH(schedules::transition_keys(11, o, rng),
                    Catch::Contains("need at least 12 frames"));
}

TEST_CASE("inverse transition weighting draws gaps with P(n) proportional to 1/n", "[recipe]") {
  schedules::TransitionOptions o;
  o.weighting = "inverse";
  o.min_gap = 1;
  o.max_gap = 4;
  schedules::Rng rng(11);
  std::map<int64_t, int> seen;
  const int draws = 60000;
  for (int i = 0; i < draws; ++i) ++seen[schedules::transition_keys(20, o, rng).back() - 10];
  const double z = 1.0 + 1.0 / 2 + 1.0 / 3 + 1.0 / 4;
  for (int64_t n = 1; n <= 4; ++n) {
    const double expected = draws / (static_cast<double>(n) * z);
    INFO("gap " << n << ": " << seen[n] << " draws, expected " << expected);
    CHECK(std::abs(seen[n] - expected) < 4 * std::sqrt(expected));  // 4 sigma
  }
}

namespace {
/// The longest run of missing frames between two consecutive keyposes.
int64_t longest_gap(const std::vector<int64_t>& keys) {
  int64_t longest = 0;
  for (size_t i = 1; i < keys.size(); ++i) longest = std::max(longest, keys[i] - keys[i - 1] - 1);
  return longest;
}
}  // namespace

TEST_CASE("random_gap leaves one gap of exactly n missing frames among the random keys",
          "[recipe]") {
  schedules::RandomGapOptions o;
  o.probability = 1.0;
  o.min_gap = 20;
  o.max_gap = 20;
  schedules::Rng rng(5);
  for (int i = 0; i < 300; ++i) {
    // r = 0: every frame is a key, so the only missing frames are the gap's.
    const auto keys = schedules::random_gap_keys(65, 0.0, o, rng);
    schedules::check_keys(keys, 65);
    REQUIRE(keys.size() == 65 - 20);
    CHECK(longest_gap(keys) == 20);
  }
  // dense_context: every frame outside the gap is a keypose, whatever the ratio.
  o.dense_context = true;
  for (int i = 0; i < 100; ++i) {
    const auto keys = schedules::random_gap_keys(65, 0.8, o, rng);
    REQUIRE(keys.size() == 65 - 20);
    CHECK(longest_gap(keys) == 20);
  }
  // truncate: the gap's target is the last keypose, so the sequence ends there; with dense
  // context the window is the LaFAN1 query's layout (every frame a key up to a, n missing, b).
  o.truncate = true;
  for (int i = 0; i < 100; ++i) {
    const auto keys = schedules::random_gap_keys(65, 0.8, o, rng);
    REQUIRE(keys.size() >= 2);
    CHECK(keys.front() == 0);
    CHECK(std::is_sorted(keys.begin(), keys.end()));
    const int64_t b = keys.back(), a = keys[keys.size() - 2];
    CHECK(b - a - 1 == 20);
    CHECK(static_cast<int64_t>(keys.size()) == a + 2);  // 0..a, then b
    CHECK(longest_gap(keys) == 20);
  }
  o.truncate = false;
  o.dense_context = false;
  // A 12-frame sequence clips the gap to N - 2 = 10.
  o.min_gap = 5;
  o.max_gap = 45;
  for (int i = 0; i < 100; ++i)
    CHECK(longest_gap(schedules::random_gap_keys(12, 0.5, o, rng)) <= 10);
  CHECK_THROWS_WITH(schedules::random_gap_keys(2, 0.5, o, rng),
                    Catch::Contains("at least 3 frames"));
  o.probability = 1.5;
  CHECK_THROWS_WITH(schedules::random_gap_keys(65, 0.5, o, rng),
                    Catch::Contains("probability must be in [0, 1]"));
}

TEST_CASE(
    "random_gap adds a long gap to the given share of sequences and keeps the masked ratio "
    "elsewhere",
    "[recipe]") {
  schedules::ScheduleOptions so;
  so.name = "random_gap";
  so.ratio = 0.8;
  so.random_gap.probability = 0.3;
  so.random_gap.min_gap = 30;
  so.random_gap.max_gap = 45;
  const auto schedule = schedules::make_schedule(so);
  CHECK(schedule->name() == "random_gap");
  CHECK(schedule->describe() ==
        "random_gap(ratio=0.8, probability=0.3, min_gap=30, max_gap=45, weighting=uniform, "
        "dense_context=false, "
        "truncate=false)");
  CHECK_FALSE(schedule->truncates());
  CHECK_THAT(so.to_string(),
             Catch::Contains("random_gap=(probability=0.3 min_gap=30 max_gap=45 weighting=uniform "
                             "dense_context=false truncate=false)"));
  {
    // With truncate the schedule ends sequences at their last keypose, so it takes no augmentation.
    auto truncating = so;
    truncating.random_gap.truncate = true;
    CHECK(schedules::make_schedule(truncating)->truncates());
    truncating.augmentation = 1;
    CHECK_THROWS_WITH(schedules::make_schedule(truncating),
                      Catch::Contains("takes no augmentation"));
  }
  schedules::ScheduleInput in;
  in.frames = 65;
  schedules::Rng rng(17);
  const int draws = 4000;
  int with_gap = 0;
  int64_t keys_without = 0;
  int without = 0;
  for (int i = 0; i < draws; ++i) {
    const auto keys = schedule->select(in, rng);
    schedules::check_keys(keys, 65);
    const int64_t g = longest_gap(keys);
    CHECK(g <= 45);
    if (g >= 30) {
      ++with_gap;
    } else {
      keys_without += static_cast<int64_t>(keys.size());
      ++without;
    }
  }
  // 13 i.i.d. keys in 65 frames leave a run of >= 30 in 0.36 % of the windows (simulated), so
  // the share is 0.3 + 0.7 * 0.0036 ≈ 0.303; 4 sigma of a binomial over 4000 draws is 0.03.
  CHECK(std::abs(with_gap / static_cast<double>(draws) - 0.303) < 0.03);
  // Without the gap: round(0.2 * 65) = 13 keys, as `random`.
  CHECK(keys_without == 13 * without);
}

TEST_CASE("training batches of the transition schedule end at the target keyframe", "[recipe]") {
  auto data = train::prepare_data({lafan1_clip(120), lafan1_clip(120, "obstacles1_subject5")}, 0.0,
                                  "", 0.0, 0, 65);
  schedules::ScheduleOptions so;
  so.name = "transition";
  auto schedule = schedules::make_schedule(so);
  CHECK(schedule->truncates());
  for (int64_t step = 0; step < 5; ++step) {
    const auto batch = train::make_training_batch(data, *schedule, step, 9, 6, 65);
    for (int64_t b = 0; b < 6; ++b) {
      const int64_t len = batch.masked.lengths[b].item<int64_t>();
      const int64_t n = len - 11;
      INFO("row " << b << " length " << len);
      CHECK(n >= 5);
      CHECK(n <= 45);
      auto keys = batch.masked.keymask[b];
      CHECK(keys.narrow(0, 0, 10).all().item<bool>());
      CHECK(keys.narrow(0, 10, n).any().item<bool>() == false);
      CHECK(keys[len - 1].item<bool>());
      CHECK(batch.masked.valid[b].sum().item<int64_t>() == len);
    }
  }
}

TEST_CASE(
    "FK positions of the pose vector equal the quaternion FK; the position loss is 0 on the truth",
    "[recipe]") {
  const auto clip = lafan1_clip(20);
  const auto layout = train::FkLayout::from(*clip.skeleton, clip.schema);
  const auto matrix_fk = train::fk_positions(clip.pose.to(torch::kDouble), layout);
  CHECK(torch::allclose(matrix_fk, rig::joint_positions(clip), 0, 1e-3));
  auto pose = clip.pose.unsqueeze(0).clone().requires_grad_(true);
  const auto mask = torch::ones({1, 20}, torch::kBool);
  const auto std = train::fk_position_std({clip.pose}, layout);
  CHECK(std.size(0) == 22 * 3);
  CHECK(std.min().item<double>() > 0);
  auto zero = train::fk_position_l1(pose, clip.pose.unsqueeze(0), layout, std, mask);
  CHECK(zero.item<double>() == Approx(0.0).margin(1e-6));
  // A 10 cm shift of the root moves every joint by 10 cm along x: the loss is sum_j 10 / std_jx.
  auto shifted = clip.pose.unsqueeze(0).clone();
  const int root_t = clip.schema.slice("Hips", "translate").offset;
  shifted.select(2, root_t).add_(10.0);
  auto l = train::fk_position_l1(pose, shifted, layout, std, mask);
  const double want = (10.0 / std.view({22, 3}).select(1, 0)).sum().item<double>();
  CHECK(l.item<double>() == Approx(want).epsilon(1e-4));
  l.backward();
  CHECK(pose.grad().abs().sum().item<double>() > 0);
}

TEST_CASE("time features hold w_t and the gap's length; the encoder gets D + 3 inputs",
          "[recipe]") {
  auto poses = torch::randn({1, 8, 6});
  auto keymask = rig::keymask_from_indices({0, 3, 7}, 8).unsqueeze(0);
  auto batch = rig::make_masked_batch(poses, keymask, torch::tensor({8}, torch::kLong));
  auto s0 = models::with_time_features(batch.s0, batch);
  REQUIRE(s0.sizes() == torch::IntArrayRef({1, 8, 9}));
  CHECK(s0[0][2][7].item<float>() == Approx(2.0 / 3.0));              // w at t = 2 in gap 0..3
  CHECK(s0[0][2][8].item<float>() == Approx(std::log1p(3.0) / 4.0));  // gap length 3
  CHECK(s0[0][5][8].item<float>() == Approx(std::log1p(4.0) / 4.0));  // gap 3..7
  CHECK(s0[0][3][7].item<float>() == 0.0f);                           // a keypose
  config::ModelConfig c;
  c.encoder.bilstm.hidden = 8;
  c.encoder.bilstm.layers = 1;
  c.head.mlp.width = 8;
  c.time_features = true;
  rig::RigSchema schema({{"j", {{"rotate", rig::AttributeKind::kRotation}}}});
  auto model = models::build_model(c, schema);
  CHECK(model->forward(batch).p_pred.sizes() == torch::IntArrayRef({1, 8, 6}));
}

TEST_CASE("the AIS interpolation prior starts at linear interpolation between the keyposes",
          "[recipe]") {
  auto c = prior_config();
  const auto schema = rotation_and_translation();
  torch::manual_seed(0);
  auto model = models::build_model(c, schema);
  auto poses = torch::randn({2, 12, 9});
  const auto batch = three_keyposes(poses);
  torch::NoGradGuard no_grad;
  const auto out = model->forward(batch);
  const auto w = batch.w.unsqueeze(-1).expand_as(out.alpha);
  const auto between = (~batch.keymask).unsqueeze(-1).expand_as(out.alpha);
  CHECK(torch::allclose(out.alpha.masked_select(between), w.masked_select(between), 0, 1e-5));
  CHECK(out.beta.max().item<double>() == Approx(1.0 / (1.0 + std::exp(4.0))).epsilon(1e-4));
  CHECK(out.beta.min().item<double>() == Approx(1.0 / (1.0 + std::exp(4.0))).epsilon(1e-4));
  // Without the prior, alpha is whatever the MLP starts at.
  c.head.interpolation_prior = false;
  auto plain = models::build_model(c, schema);
  CHECK(!torch::allclose(plain->forward(batch).alpha.masked_select(between),
                         w.masked_select(between), 0, 1e-2));
}

TEST_CASE("re-centring on the mean keypose: translating every key translates the prediction",
          "[recipe]") {
  // With model.recentre, the network sees translation slots relative to the keyposes' mean, so a
  // rigid shift of the keys shifts a direct head's prediction by exactly that shift. Without it
  // the same shift changes what the network sees, and the prediction does not follow.
  config::ModelConfig c;
  c.encoder.bilstm.hidden = 8;
  c.encoder.bilstm.layers = 1;
  c.head.name = "direct";
  c.head.mlp.width = 8;
  rig::RigSchema schema({{"j", {{"rotate", rig::AttributeKind::kRotation}}},
                         {"t", {{"translate", rig::AttributeKind::kTranslation}}}});
  auto poses = torch::randn({2, 12, 9});
  auto shift = torch::zeros({1, 1, 9});
  shift.narrow(2, 6, 3).copy_(torch::tensor({5.0, -3.0, 2.0}).view({1, 1, 3}));
  auto keymask = rig::keymask_from_indices({0, 4, 11}, 12).unsqueeze(0).repeat({2, 1});
  const auto lengths = torch::tensor({12, 9}, torch::kLong);  // the second window is padded
  auto batch = rig::make_masked_batch(poses, keymask, lengths);
  auto moved = rig::make_masked_batch(poses + shift, keymask, lengths);
  const auto valid = batch.valid.unsqueeze(2);
  torch::NoGradGuard no_grad;
  for (const bool recentre : {true, false}) {
    INFO("recentre " << recentre);
    c.recentre = recentre;
    torch::manual_seed(1);
    auto model = models::build_model(c, schema);
    const auto a = model->forward(batch).p_pred;
    const auto b = model->forward(moved).p_pred;
    const auto want = torch::where(valid, a + shift, torch::zeros_like(a));
    CHECK(torch::allclose(b, want, 1e-5, 1e-5) == recentre);
    // Rotation slots never move, and the training path re-centres the target the same way.
    if (recentre) {
      CHECK(torch::allclose(b.narrow(2, 0, 6), a.narrow(2, 0, 6), 1e-5, 1e-5));
      CHECK(torch::allclose(model->forward_train(moved, poses + shift).p_pred, b, 1e-5, 1e-5));
    }
  }
  // The slots are the schema's translations, and a config key turns it on.
  c.recentre = true;
  CHECK(models::build_model(c, schema)->options.recentred() == std::vector<int64_t>{6, 7, 8});
}

TEST_CASE("the FK position loss reduced per sequence is the mean of each sequence's own loss",
          "[recipe]") {
  const auto clip = lafan1_clip(12);
  const auto layout = train::FkLayout::from(*clip.skeleton, clip.schema);
  const auto std = train::fk_position_std({clip.pose}, layout);
  auto gt = clip.pose.unsqueeze(0).repeat({2, 1, 1});
  auto pred = gt.clone();
  const int root_t = clip.schema.slice("Hips", "translate").offset;
  pred.select(2, root_t).add_(torch::arange(12).to(torch::kFloat).unsqueeze(0).repeat({2, 1}));
  auto mask = torch::ones({2, 12}, torch::kBool);
  mask[1].narrow(0, 4, 8).fill_(false);  // sequence 1 counts 4 frames, sequence 0 all 12
  auto one = [&](int b) {
    return train::fk_position_l1(pred.narrow(0, b, 1), gt.narrow(0, b, 1), layout, std,
                                 mask.narrow(0, b, 1))
        .item<double>();
  };
  const double per_sequence =
      train::fk_position_l1(pred, gt, layout, std, mask, train::LossReduction::kSequences)
          .item<double>();
  CHECK(per_sequence == Approx((one(0) + one(1)) / 2.0).epsilon(1e-5));
  const double per_frame = train::fk_position_l1(pred, gt, layout, std, mask).item<double>();
  CHECK(per_frame == Approx((12 * one(0) + 4 * one(1)) / 16.0).epsilon(1e-5));
  CHECK(per_frame > per_sequence);  // the long sequence's later frames err most
}

TEST_CASE("AIS residual synthesis: a gated offset from the learned interpolation, starting at it",
          "[recipe]") {
  auto c = prior_config();
  c.head.mlp.depth = 1;
  c.head.synthesis = "residual";
  torch::manual_seed(0);
  auto model = models::build_model(c, rotation_and_translation());
  auto poses = torch::randn({2, 12, 9});
  const auto batch = three_keyposes(poses);
  auto out = model->forward(batch);
  const auto w = batch.w.unsqueeze(-1).expand_as(out.alpha);
  const auto linear = batch.p_prev + w * (batch.p_next - batch.p_prev);
  // At initialisation: alpha = w, beta = 0.5, p_synth = p_interp, p_pred = linear interpolation.
  CHECK(torch::allclose(out.p_pred, linear, 0, 1e-5));
  CHECK(out.beta.min().item<double>() == Approx(0.5));
  CHECK(out.beta.max().item<double>() == Approx(0.5));
  CHECK(torch::allclose(out.p_synth, out.p_interp, 0, 1e-6));
  // The offset gets gradient at once (beta = 0.5), unlike the absolute path's near-closed gate.
  (out.p_pred - poses).abs().sum().backward();
  auto head = model->head->named_parameters();
  CHECK(head["mlp_synth.layers.0.weight"].grad().abs().sum().item<double>() > 0);
  // Away from initialisation the identity p_pred = p_interp + beta (p_synth - p_interp) holds.
  {
    torch::NoGradGuard no_grad;
    for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.3);
    out = model->forward(batch);
    const auto between = (~batch.keymask).unsqueeze(-1).expand_as(out.p_pred);
    const auto blend = out.p_interp + out.beta * (out.p_synth - out.p_interp);
    CHECK(
        torch::allclose(out.p_pred.masked_select(between), blend.masked_select(between), 0, 1e-5));
    CHECK(!torch::allclose(out.p_synth, out.p_interp, 0, 1e-3));
  }
}

TEST_CASE("the spline interpolation path starts the learned heads at the spline baseline",
          "[recipe]") {
  const auto schema = rotation_and_translation();
  auto poses = torch::randn({2, 12, 9});
  const auto batch = three_keyposes(poses);
  const auto spline = eval::spline(batch);
  const auto w = batch.w.unsqueeze(-1);
  const auto linear = batch.p_prev + w * (batch.p_next - batch.p_prev);
  REQUIRE(!torch::allclose(spline, linear, 0, 1e-3));  // the example tells the two apart
  const auto between = (~batch.keymask).unsqueeze(-1).expand_as(spline);
  for (const std::string head : {"ais", "ais_residual", "interp_only", "interp_offset"}) {
    INFO(head);
    auto c = prior_config();
    c.head.mlp.depth = 1;
    c.head.name = head == "ais_residual" ? "ais" : head;
    if (head == "ais_residual") c.head.synthesis = "residual";
    c.head.interpolation = "spline";
    torch::manual_seed(0);
    auto model = models::build_model(c, schema);
    auto out = model->forward(batch);
    // alpha = w_t at the start, so p_interp is the spline; keyposes stay exact.
    CHECK(torch::allclose(out.p_interp, spline, 0, 1e-5));
    CHECK(torch::equal(out.p_pred.masked_select(~between), poses.masked_select(~between)));
    if (head != "ais")
      CHECK(torch::allclose(out.p_pred, spline, 0, 1e-5));  // zero offset / beta 0.5 of 0
    // alpha still learns: the loss reaches MLP^alpha through the spline path.
    (out.p_pred - poses).abs().sum().backward();
    CHECK(model->head->named_parameters()["mlp_alpha.layers.0.weight"]
              .grad()
              .abs()
              .sum()
              .item<double>() > 0);
    // Away from initialisation p_interp = spline + lerp(alpha) - lerp(w): alpha retimes the spline.
    torch::NoGradGuard no_grad;
    for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.3);
    out = model->forward(batch);
    const auto retimed = spline + (batch.p_next - batch.p_prev) * (out.alpha - w);
    CHECK(torch::allclose(out.p_interp.masked_select(between), retimed.masked_select(between), 0,
                          1e-5));
  }
  // Slots constant in the training data are predicted on the head's fixed path: the spline too.
  {
    auto training = torch::randn({40, 9});
    training.select(1, 6).fill_(0.5);  // the translation's x never moves in training
    const auto normalizer = rig::Normalizer::fit({training}, schema);
    REQUIRE(normalizer.constant_slots() == std::vector<int64_t>{6});
    auto c = prior_config();
    c.head.mlp.depth = 1;
    c.head.synthesis = "residual";
    c.head.interpolation = "spline";
    auto model = models::build_model(c, schema, &normalizer);
    torch::NoGradGuard no_grad;
    CHECK(torch::allclose(model->forward(batch).p_pred, spline, 0, 1e-5));
    c.head.interpolation = "linear";  // and linear interpolation for a linear head
    model = models::build_model(c, schema, &normalizer);
    CHECK(torch::allclose(model->forward(batch).p_pred.select(2, 6), linear.select(2, 6), 0, 1e-5));
  }
  // spline_incoming: the spline with each key's incoming secant.
  auto c = prior_config();
  c.head.mlp.depth = 1;
  c.head.synthesis = "residual";
  c.head.interpolation = "spline_incoming";
  auto model = models::build_model(c, schema);
  torch::NoGradGuard no_grad;
  const auto incoming = eval::spline(batch, {eval::TangentMode::kIncoming});
  REQUIRE(!torch::allclose(incoming, spline, 0, 1e-3));
  CHECK(torch::allclose(model->forward(batch).p_pred, incoming, 0, 1e-5));
  // spline_blender: Blender's AUTO_CLAMPED Bezier.
  c.head.interpolation = "spline_blender";
  model = models::build_model(c, schema);
  const auto blender = eval::spline(batch, {eval::TangentMode::kBlender});
  REQUIRE(!torch::allclose(blender, spline, 0, 1e-3));
  CHECK(torch::allclose(model->forward(batch).p_pred, blender, 0, 1e-5));
}

TEST_CASE("the spline gate scales the spline's offset by gamma = 1 + MLP(h), starting at 1",
          "[recipe]") {
  const auto schema = rotation_and_translation();
  auto poses = torch::randn({2, 12, 9});
  const auto batch = three_keyposes(poses);
  auto c = prior_config();
  c.head.mlp.depth = 1;
  c.head.synthesis = "residual";
  c.head.interpolation = "spline_incoming";
  c.head.spline_gate = true;
  torch::manual_seed(0);
  auto model = models::build_model(c, schema);
  const auto incoming = eval::spline(batch, {eval::TangentMode::kIncoming});
  auto out = model->forward(batch);
  CHECK(torch::allclose(out.p_pred, incoming, 0, 1e-5));  // gamma = 1 at the start
  (out.p_pred - poses).abs().sum().backward();
  auto params = model->head->named_parameters();
  REQUIRE(params.contains("mlp_gamma.layers.0.weight"));
  CHECK(params["mlp_gamma.layers.0.weight"].grad().abs().sum().item<double>() > 0);
  // With MLP^gamma's bias at -1 (gamma = 0) and alpha = w, p_interp is linear interpolation; at
  // -0.5, halfway between it and the spline.
  torch::NoGradGuard no_grad;
  const auto w = batch.w.unsqueeze(-1);
  const auto linear = batch.p_prev + w * (batch.p_next - batch.p_prev);
  for (const double bias : {-1.0, -0.5}) {
    params["mlp_gamma.layers.0.bias"].fill_(bias);
    out = model->forward(batch);
    const auto expected = linear + (1.0 + bias) * (incoming - linear);
    CHECK(torch::allclose(out.p_interp, expected, 0, 1e-5));
  }
}

TEST_CASE("facing the root forward turns a window as the LaFAN1 benchmark prepares its windows",
          "[recipe]") {
  const auto clip = lafan1_clip(200);
  eval::Lafan1Skeleton skeleton;
  // The benchmark's own preprocessing (quaternions, mean root XZ, +X at frame past-1 = 9).
  const auto bench = eval::lafan1_windows({testing::data_dir() + "/lafan1/ground1_subject5.bvh"},
                                          65, 40, 10, &skeleton);
  const int root_t = clip.schema.slice("Hips", "translate").offset;
  for (int64_t w = 0; w < 3; ++w) {
    const int64_t start = bench.starts[static_cast<size_t>(w)];
    const auto window =
        rig::make_root_relative(clip.pose.narrow(0, start, 65), clip.schema, clip.root_controller);
    const auto ours = rig::face_root_forward(window, clip.schema, clip.root_controller, 9);
    auto theirs =
        eval::lafan1_to_pose(bench.local_quats[w], bench.root_positions[w], skeleton, clip.schema);
    theirs = rig::make_root_relative(theirs, clip.schema, clip.root_controller).to(torch::kFloat);
    INFO("window " << w << " at frame " << start);
    CHECK((ours - window).abs().max().item<double>() > 0.1);  // it did turn
    // Every joint's 6D rotation (the root's turned, the others local) and the root's path agree.
    auto rotations = torch::ones({ours.size(1)}, torch::kBool);
    rotations.narrow(0, root_t, 3).fill_(false);
    CHECK(torch::allclose(ours.index({torch::indexing::Slice(), rotations}),
                          theirs.index({torch::indexing::Slice(), rotations}), 0, 1e-4));
    CHECK(torch::allclose(ours.narrow(1, root_t, 3), theirs.narrow(1, root_t, 3), 0, 1e-2));  // cm
    // Turning a window that already faces +X changes nothing.
    CHECK(torch::allclose(rig::face_root_forward(ours, clip.schema, clip.root_controller, 9), ours,
                          0, 1e-5));
  }
  rig::RigSchema translation_only({{"root", {{"translate", rig::AttributeKind::kTranslation}}}});
  CHECK_THROWS_WITH(rig::face_root_forward(torch::zeros({4, 3}), translation_only, 0, 1),
                    Catch::Contains("root controller 'root' has no rotation"));
}

TEST_CASE("data.facing_frame turns the training windows and refits the normaliser on them",
          "[recipe]") {
  std::vector<rig::Clip> clips = {lafan1_clip(120, "ground1_subject5"),
                                  lafan1_clip(120, "obstacles1_subject5")};
  auto data = train::prepare_data(clips, 0.0, "obstacles1", 0.0, 0, 50);
  const auto before = data.normalizer.denormalise(train::window_pose(data, data.train[0], 30, 50));
  train::set_facing_frame(data, 9, 50);
  CHECK(data.facing_frame == 9);
  const auto& c = data.clips[static_cast<size_t>(data.train[0])];
  const auto after = data.normalizer.denormalise(train::window_pose(data, data.train[0], 30, 50));
  const auto want = rig::face_root_forward(before, c.schema, c.root_controller, 9);
  CHECK(torch::allclose(after, want, 0, 1e-3));
  // The normaliser's root statistics are those of the turned windows.
  const auto turned = train::training_windows(data, 50);
  CHECK(torch::allclose(rig::Normalizer::fit(turned, data.schema).normalise(turned[0]),
                        data.normalizer.normalise(turned[0]), 0, 1e-6));
  // Turning it off gives the windows and the statistics of before.
  train::set_facing_frame(data, -1, 50);
  CHECK(data.facing_frame == -1);
  CHECK(
      torch::allclose(data.normalizer.denormalise(train::window_pose(data, data.train[0], 30, 50)),
                      before, 0, 1e-3));
  const auto plain = train::training_windows(data, 50);
  CHECK(torch::allclose(rig::Normalizer::fit(plain, data.schema).normalise(plain[0]),
                        data.normalizer.normalise(plain[0]), 0, 1e-6));
}

#include <limits>
#include <nlohmann/json.hpp>

#include "aislib/rig/masking.h"
#include "aislib/rig/schema.h"
#include "support.h"

using namespace aislib::rig;

namespace {
RigSchema small_rig() {
  return RigSchema(
      {{"root", {{"translate", AttributeKind::kTranslation}, {"rotate", AttributeKind::kRotation}}},
       {"arm_L", {{"rotate", AttributeKind::kRotation}, {"ik", AttributeKind::kDiscrete, 2}}},
       {"face",
        {{"scale", AttributeKind::kScale},
         {"smile", AttributeKind::kScalar},
         {"mouth", AttributeKind::kDiscrete, 5}}}});
}
}  // namespace

TEST_CASE("schema lays out p in controller order with the documented widths", "[rig]") {
  auto rig = small_rig();
  CHECK(rig.pose_dim() == 3 + 6 + 6 + 3 + 1);
  CHECK(rig.discrete_dim() == 2);
  CHECK(rig.rotation_offsets() == std::vector<int>{3, 9});
  CHECK(rig.slice("face", "smile").offset == 18);
  CHECK(rig.slice("face", "scale").offset == 15);
  auto norm = rig.normalised_mask();
  CHECK(std::count(norm.begin(), norm.end(), true) == 6);
  CHECK(rig.dimension_names()[4] == "root.rotate[1]");
  CHECK_THROWS_WITH(rig.slice("face", "nose"), Catch::Contains("no continuous attribute 'nose'"));
  CHECK_THROWS_WITH(rig.add_controller({"root", {}}),
                    Catch::Contains("duplicate controller 'root'"));
}

TEST_CASE("schema JSON round trip and differences name controllers", "[rig]") {
  auto rig = small_rig();
  auto back = RigSchema::from_json(rig.to_json());
  CHECK(back == rig);
  CHECK(back.pose_dim() == rig.pose_dim());
  RigSchema other(
      {{"root", {{"translate", AttributeKind::kTranslation}, {"rotate", AttributeKind::kRotation}}},
       {"leg_R", {{"rotate", AttributeKind::kRotation}}}});
  auto diff = rig.difference(other);
  CHECK_THAT(diff, Catch::Contains("missing controllers: leg_R"));
  CHECK_THAT(diff, Catch::Contains("extra controllers: arm_L, face"));
  auto j = rig.to_json();
  j["pose_dim"] = 7;
  CHECK_THROWS_WITH(RigSchema::from_json(j), Catch::Contains("declares pose_dim 7"));
}

TEST_CASE("S0, p_prev, p_next match a hand-worked 7-frame example with padding", "[rig]") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto poses =
      torch::tensor(std::vector<float>{10, 11, 12, 13, 14, 15, 16, 20, 21, 22, 23, 24, nan, nan})
          .view({2, 7, 1});
  auto keymask = torch::zeros({2, 7}, torch::kBool);
  keymask[0][3] = true;  // sequence 0: keys {0, 3, 6}, 0 and 6 forced
  keymask[1][2] = true;  // sequence 1: keys {0, 2, 4}, 4 = length-1 forced
  keymask[1][6] = true;  // a key on padding is ignored
  auto lengths = torch::tensor({7, 5}, torch::kLong);
  auto mb = make_masked_batch(poses, keymask, lengths);

  auto expect_long = [](const torch::Tensor& got, std::vector<int64_t> want) {
    CHECK(got.to(torch::kLong).flatten().equal(torch::tensor(want, torch::kLong)));
  };
  expect_long(mb.prev_index, {0, 0, 0, 3, 3, 3, 6, 0, 0, 2, 2, 4, 4, 4});
  expect_long(mb.next_index, {0, 3, 3, 3, 6, 6, 6, 0, 2, 2, 4, 4, 4, 4});
  expect_long(mb.keymask, {1, 0, 0, 1, 0, 0, 1, 1, 0, 1, 0, 1, 0, 0});
  expect_long(mb.valid, {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0});
  auto w = torch::tensor(
      std::vector<float>{0.f, 1.f / 3, 2.f / 3, 0, 1.f / 3, 2.f / 3, 0, 0, 0.5, 0, 0.5, 0, 0, 0});
  CHECK(torch::allclose(mb.w.flatten(), w));
  auto p_prev =
      torch::tensor(std::vector<float>{10.f, 10, 10, 13, 13, 13, 16, 20, 20, 22, 22, 24, 24, 24});
  auto p_next =
      torch::tensor(std::vector<float>{10.f, 13, 13, 13, 16, 16, 16, 20, 22, 22, 24, 24, 24, 24});
  CHECK(mb.p_prev.flatten().equal(p_prev));
  CHECK(mb.p_next.flatten().equal(p_next));
  auto s0 = torch::tensor(std::vector<float>{10.f, 0, 0, 1, 0,  1, 13, 0, 0,  1, 0, 1, 16, 0,
                                             20,   0, 0, 1, 22, 0, 0,  1, 24, 0, 0, 0, 0,  0})
                .view({2, 7, 2});
  CHECK(mb.s0.equal(s0));
  CHECK(mb.s0.size(2) == 2);
}

namespace {
// The masked batch in vectorised tensor ops (cummax/cummin of key indices), a formulation
// independent of make_masked_batch's per-sequence loops.
struct VectorisedMask {
  torch::Tensor key, valid, prev, next, w, p_prev, p_next, s0;
};
VectorisedMask vectorised_mask(const torch::Tensor& poses, const torch::Tensor& keymask,
                               const torch::Tensor& len) {
  const int64_t B = poses.size(0), N = poses.size(1), D = poses.size(2);
  auto t = torch::arange(N, torch::kLong).unsqueeze(0).expand({B, N});
  auto last = (len - 1).unsqueeze(1);
  VectorisedMask m;
  m.valid = t < len.unsqueeze(1);
  m.key = (keymask | (t == 0) | (t == last)) & m.valid;
  m.prev = std::get<0>(torch::where(m.key, t, torch::full_like(t, -1)).cummax(1));
  m.next =
      std::get<0>(torch::where(m.key, t, torch::full_like(t, N)).flip({1}).cummin(1)).flip({1});
  m.prev = torch::where(m.valid, m.prev, last.expand({B, N}));
  m.next = torch::where(m.valid, m.next, last.expand({B, N}));
  auto span = (m.next - m.prev).to(poses.scalar_type());
  m.w = torch::where(span > 0, (t - m.prev).to(poses.scalar_type()) / span.clamp_min(1),
                     torch::zeros_like(span));
  m.p_prev = poses.gather(1, m.prev.unsqueeze(2).expand({B, N, D}));
  m.p_next = poses.gather(1, m.next.unsqueeze(2).expand({B, N, D}));
  auto bit = (m.valid & ~m.key).unsqueeze(2).to(poses.scalar_type());
  m.s0 = torch::cat({torch::where(m.key.unsqueeze(2), poses, torch::zeros_like(poses)), bit}, 2);
  return m;
}
}  // namespace

TEST_CASE("the masked batch equals its vectorised formulation on random keys and lengths",
          "[rig]") {
  torch::manual_seed(3);
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    const int64_t B = 9, N = 23, D = 5;
    auto poses = torch::randn({B, N, D}, dtype);
    auto keymask = torch::rand({B, N}) < 0.3;
    auto len = torch::randint(1, N + 1, {B}, torch::kLong);
    len[0] = 1;  // a single frame: its only keypose is both ends
    len[1] = N;
    auto mb = make_masked_batch(poses, keymask, len);
    const auto want = vectorised_mask(poses, keymask, len);
    CHECK(mb.keymask.equal(want.key));
    CHECK(mb.valid.equal(want.valid));
    CHECK(mb.prev_index.equal(want.prev));
    CHECK(mb.next_index.equal(want.next));
    CHECK(mb.w.scalar_type() == dtype);
    CHECK(mb.w.equal(want.w));
    CHECK(mb.p_prev.equal(want.p_prev));
    CHECK(mb.p_next.equal(want.p_next));
    CHECK(mb.s0.equal(want.s0));
    CHECK(mb.lengths.equal(len));
  }
  // The batch is input data: a pose that requires grad is refused rather than silently detached.
  auto leaf = torch::zeros({1, 4, 2}, torch::requires_grad());
  CHECK_THROWS_WITH(make_masked_batch(leaf, torch::zeros({1, 4}, torch::kBool), torch::tensor({4})),
                    Catch::Contains("poses must not require grad"));
}

TEST_CASE("masking rejects inconsistent shapes and keys out of range", "[rig]") {
  auto poses = torch::zeros({2, 5, 3});
  CHECK_THROWS_WITH(
      make_masked_batch(poses, torch::zeros({2, 4}, torch::kBool), torch::tensor({5, 5})),
      Catch::Contains("keymask must be [B, N] = [2, 5]"));
  CHECK_THROWS_WITH(
      make_masked_batch(poses, torch::zeros({2, 5}, torch::kBool), torch::tensor({6, 5})),
      Catch::Contains("lengths must lie in [1, N]"));
  CHECK_THROWS_WITH(keymask_from_indices({0, 9}, 5),
                    Catch::Contains("keypose 9 is outside the clip (frames 0 to 4)"));
  CHECK(keymask_from_indices({0, 2, 4}, 5)
            .to(torch::kLong)
            .equal(torch::tensor({1, 0, 1, 0, 1}, torch::kLong)));
}

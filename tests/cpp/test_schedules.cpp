// Keypose schedules: DBA, augmentation levels, random, uniform, lafan1, production, registry.
#include <chrono>
#include <cmath>
#include <set>

#include "aislib/core/error.h"
#include "aislib/data/dataset.h"
#include "aislib/data/synthetic.h"
#include "aislib/io/curves.h"
#include "aislib/rig/clip.h"
#include "aislib/schedules/augmentation.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/schedules/lafan1.h"
#include "aislib/schedules/production.h"
#include "aislib/schedules/random.h"
#include "aislib/schedules/registry.h"
#include "aislib/schedules/uniform.h"
#include "aislib/train/pipeline.h"
#include "support.h"

using namespace aislib;
using namespace aislib::schedules;

namespace {

/// Held poses joined by fast eased transitions, in D dimensions; returns the hold boundaries
/// (first and last frame of every hold) through `boundaries`.
torch::Tensor held_signal(int64_t dim, uint64_t seed, std::vector<int64_t>& boundaries) {
  Rng rng(seed);
  std::vector<std::vector<double>> frames;
  std::vector<double> pose(dim);
  for (auto& v : pose) v = uniform(rng, -1, 1);
  boundaries.clear();
  for (int segment = 0; segment < 12; ++segment) {
    const int64_t hold = uniform_int(rng, 4, 14);
    boundaries.push_back(static_cast<int64_t>(frames.size()));
    for (int64_t i = 0; i < hold; ++i) frames.push_back(pose);
    boundaries.push_back(static_cast<int64_t>(frames.size()) - 1);
    if (segment == 11) break;
    std::vector<double> target(dim);
    for (auto& v : target) v = uniform(rng, -1, 1);
    const int64_t move = uniform_int(rng, 3, 6);  // frames strictly between the two holds
    for (int64_t i = 1; i <= move; ++i) {
      const double u = static_cast<double>(i) / (move + 1);
      const double w = u * u * (3 - 2 * u);  // ease in / ease out
      std::vector<double> p(dim);
      for (int64_t d = 0; d < dim; ++d) p[d] = (1 - w) * pose[d] + w * target[d];
      frames.push_back(p);
    }
    pose = target;
  }
  torch::Tensor x = torch::empty({static_cast<int64_t>(frames.size()), dim}, torch::kDouble);
  for (size_t t = 0; t < frames.size(); ++t)
    for (int64_t d = 0; d < dim; ++d) x[t][d] = frames[t][d];
  return x;
}

bool within(const std::vector<int64_t>& keys, int64_t frame, int64_t tolerance) {
  for (int64_t k : keys)
    if (std::abs(k - frame) <= tolerance) return true;
  return false;
}

void require_valid(const std::vector<int64_t>& keys, int64_t n) {
  REQUIRE(!keys.empty());
  REQUIRE(keys.front() == 0);
  REQUIRE(keys.back() == n - 1);
  for (size_t i = 1; i < keys.size(); ++i) REQUIRE(keys[i] > keys[i - 1]);
}

}  // namespace

TEST_CASE("match_keys counts one-to-one matches within the tolerance", "[schedules]") {
  // Reference interior keys 5, 10, 20; predictions 4 (->5), 6 (5 already used: no), 11 (->10),
  // 30 (none). Ends 0 and 40 are excluded.
  const auto m = match_keys({0, 4, 6, 11, 30, 40}, {0, 5, 10, 20, 40}, 41, 1);
  CHECK(m.predicted == 4);
  CHECK(m.reference == 3);
  CHECK(m.matched == 2);
  CHECK(m.precision() == Approx(0.5));
  CHECK(m.recall() == Approx(2.0 / 3.0));
  const auto with_ends = match_keys({0, 4, 40}, {0, 5, 40}, 41, 1, false);
  CHECK(with_ends.matched == 3);
  CHECK(match_keys({0, 3, 40}, {0, 5, 40}, 41, 1).matched == 0);
  CHECK(match_keys({0, 3, 40}, {0, 5, 40}, 41, 2).matched == 1);
}

TEST_CASE("finalize_keys and check_keys", "[schedules]") {
  CHECK(finalize_keys({7, 3, 3, 12, -1}, 10) == std::vector<int64_t>{0, 3, 7, 9});
  CHECK_THROWS_WITH(check_keys({0, 3, 3, 9}, 10),
                    "keyposes must be sorted and unique: 3 is followed by 3");
  CHECK_THROWS_WITH(check_keys({0, 3}, 10),
                    "keyposes must start at frame 0 and end at frame N-1 = 9");
}

TEST_CASE("DBA speeds: held frames have rest speed 0 at both ends of the hold", "[schedules]") {
  // x = 0 0 0 1 2 2 : steps e = 0 0 1 1 0
  const torch::Tensor x =
      torch::tensor({0.0, 0.0, 0.0, 1.0, 2.0, 2.0}, torch::kDouble).reshape({6, 1});
  const torch::Tensor s = dba_speeds(x);
  const std::vector<double> motion{0, 0, 0.5, 1, 0.5, 0};
  const std::vector<double> rest{0, 0, 0, 1, 0, 0};
  for (int t = 0; t < 6; ++t) {
    CHECK(s[0][t].item<double>() == Approx(motion[t]));
    CHECK(s[1][t].item<double>() == Approx(rest[t]));
  }
  // Weights scale each dimension of the velocity before the norm.
  const torch::Tensor x2 = torch::tensor({0.0, 0.0, 3.0, 4.0}, torch::kDouble).reshape({2, 2});
  CHECK(dba_speeds(x2)[0][0].item<double>() == Approx(5.0));
  CHECK(dba_speeds(x2, {2.0, 0.0})[0][0].item<double>() == Approx(6.0));
  CHECK_THROWS_WITH(dba_speeds(x2, {1.0}),
                    "DBA weights have 1 values but the sequence has 2 dimensions");
}

TEST_CASE("DBA smoothing: normalised Gaussians at sigma0 * 2^(k/2), edges replicated",
          "[schedules]") {
  DbaOptions o;
  o.sigma0 = 1.0;
  o.num_scales = 3;
  const int64_t n = 41;
  torch::Tensor s = torch::zeros({2, n}, torch::kDouble);
  s[0][20] = 1.0;   // impulse: the output is the kernel itself
  s[1].fill_(3.0);  // constant: stays constant (normalised, replicated edges)
  const torch::Tensor g = dba_smooth(s, o);
  REQUIRE(g.sizes() == torch::IntArrayRef({2, 3, n}));
  for (int k = 0; k < 3; ++k) {
    const double sigma = std::pow(2.0, k / 2.0);
    const int radius = static_cast<int>(std::ceil(4 * sigma));
    double total = 0;
    for (int i = -radius; i <= radius; ++i) total += std::exp(-0.5 * i * i / (sigma * sigma));
    for (int i : {0, 1, 3}) {
      CHECK(g[0][k][20 + i].item<double>() ==
            Approx(std::exp(-0.5 * i * i / (sigma * sigma)) / total)
                .epsilon(1e-12));  // accumulated in float64
    }
    CHECK(g[1][k].min().item<double>() == Approx(3.0));
    CHECK(g[1][k].max().item<double>() == Approx(3.0));
  }
}

TEST_CASE("DBA puts keyposes at the hold boundaries within one frame", "[schedules]") {
  for (uint64_t seed : {1u, 2u, 3u, 4u}) {
    std::vector<int64_t> boundaries;
    const torch::Tensor x = held_signal(7, seed, boundaries);
    const int64_t n = x.size(0);
    const auto keys = dba_keyposes(x);
    require_valid(keys, n);
    for (int64_t b : boundaries) {
      INFO("seed " << seed << " boundary " << b << " keys " << Catch::Detail::stringify(keys));
      CHECK(within(keys, b, 1));
    }
    for (int64_t k : keys) {
      INFO("seed " << seed << " key " << k);
      CHECK(within(boundaries, k, 1));
    }
  }
}

TEST_CASE("DBA is invariant to a constant offset and stable under small noise", "[schedules]") {
  std::vector<int64_t> boundaries;
  const torch::Tensor x = held_signal(12, 11, boundaries);
  const auto keys = dba_keyposes(x);
  const torch::Tensor offset = torch::linspace(-50, 80, 12, torch::kDouble);
  CHECK(dba_keyposes(x + offset) == keys);
  CHECK(dba_keyposes(x.to(torch::kFloat)) == keys);

  // Noise at 0.1% of the pose range: every key has a partner within one frame and the number of
  // keys changes by at most one.
  torch::manual_seed(5);
  const torch::Tensor noisy = x + 1e-3 * torch::randn_like(x);
  const auto noisy_keys = dba_keyposes(noisy);
  const auto m = match_keys(noisy_keys, keys, x.size(0), 1);
  CHECK(m.recall() >= 0.95);
  CHECK(m.precision() >= 0.95);
  CHECK(std::abs(static_cast<int64_t>(noisy_keys.size()) - static_cast<int64_t>(keys.size())) <= 1);
  // Much larger noise drowns the holds: DBA must still return a valid schedule.
  require_valid(dba_keyposes(x + 0.2 * torch::randn_like(x)), x.size(0));
}

TEST_CASE("DBA finds the turning points of a continuous oscillation", "[schedules]") {
  // x(t) = sin(2 pi t / 40): speed minima at t = 10 + 20 j.
  const int64_t n = 161;
  const torch::Tensor t = torch::arange(n, torch::kDouble);
  const torch::Tensor x = torch::sin(t * (2 * M_PI / 40)).reshape({n, 1});
  const auto keys = dba_keyposes(x);
  std::vector<int64_t> expected{0};
  for (int64_t k = 10; k < n - 1; k += 20) expected.push_back(k);
  expected.push_back(n - 1);
  REQUIRE(keys.size() == expected.size());
  for (size_t i = 0; i < keys.size(); ++i) CHECK(std::abs(keys[i] - expected[i]) <= 1);
}

TEST_CASE("DBA keeps only persistent minima, under the minimum gap", "[schedules]") {
  std::vector<int64_t> boundaries;
  const torch::Tensor x = held_signal(5, 21, boundaries);
  DbaOptions o;
  DbaTrace trace;
  const auto keys = dba_keyposes(x, o, &trace);
  REQUIRE(static_cast<int>(trace.minima.size()) == o.num_scales);
  for (size_t i = 1; i < keys.size(); ++i) CHECK(keys[i] - keys[i - 1] >= o.min_gap);
  for (int64_t k : keys) {
    if (k == 0 || k == x.size(0) - 1) continue;
    bool found = false;
    for (const auto& track : trace.tracks)
      found = found || (track.frame == k && track.num_scales >= o.min_scales);
    CHECK(found);
  }
  // Asking for persistence over every scale keeps fewer keys; a larger gap keeps fewer too.
  DbaOptions strict = o;
  strict.min_scales = o.num_scales;
  CHECK(dba_keyposes(x, strict).size() <= keys.size());
  DbaOptions wide = o;
  wide.min_gap = 12;
  const auto wide_keys = dba_keyposes(x, wide);
  for (size_t i = 1; i < wide_keys.size(); ++i) CHECK(wide_keys[i] - wide_keys[i - 1] >= 12);
  CHECK(wide_keys.size() < keys.size());
}

TEST_CASE("DBA edge cases and option errors", "[schedules]") {
  CHECK(dba_keyposes(torch::zeros({2, 3})) == std::vector<int64_t>{0, 1});
  CHECK(dba_keyposes(torch::zeros({50, 3})) == std::vector<int64_t>{0, 49});
  CHECK_THROWS_WITH(dba_keyposes(torch::zeros({1, 3})), "DBA needs at least 2 frames, got 1");
  DbaOptions bad;
  bad.sigma0 = 0;
  bad.min_scales = 11;
  CHECK_THROWS_WITH(dba_keyposes(torch::zeros({5, 1}), bad),
                    "dba.sigma0 must be > 0 (got 0); dba.min_scales must be in 1..num_scales=10 "
                    "(got 11)");
}

TEST_CASE("DBA on one hour of 24-fps data at D=596 gives valid keyposes (time: bench/bench_eval)",
          "[schedules]") {
  const int64_t n = 24 * 3600;
  torch::manual_seed(0);
  // A random walk in steps, so that there are holds and moves.
  const torch::Tensor steps =
      torch::randn({n, 596}) * (torch::rand({n, 1}) < 0.3).to(torch::kFloat);
  const torch::Tensor x = steps.cumsum(0);
  const auto start = std::chrono::steady_clock::now();
  const auto keys = dba_keyposes(x);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  WARN("DBA on " << n << " x 596 frames: " << seconds << " s, " << keys.size() << " keyposes");
  require_valid(keys, n);
}

TEST_CASE("Augmentation levels: valid schedules and strictly more change per level",
          "[schedules]") {
  const int64_t n = 224;
  std::vector<int64_t> base = uniform_keys(n, 7);
  double previous = 0;
  for (int level = 1; level <= 3; ++level) {
    const auto params = AugmentationParams::level(level);
    Rng rng(100 + level);
    double changed = 0;
    for (int draw = 0; draw < 10000; ++draw) {
      const auto keys = augment_keys(base, n, params, rng);
      REQUIRE(keys.front() == 0);
      REQUIRE(keys.back() == n - 1);
      for (size_t i = 1; i < keys.size(); ++i) REQUIRE(keys[i] > keys[i - 1]);
      changed += static_cast<double>(count_changed_keys(base, keys));
    }
    changed /= 10000;
    INFO("level " << level << " mean changed keys " << changed);
    CHECK(changed > previous);
    previous = changed;
  }
  Rng rng(1);
  CHECK(augment_keys(base, n, AugmentationParams::level(0), rng) == base);
  CHECK_THROWS_WITH(AugmentationParams::level(4), "augmentation level must be 0..3 (got 4)");
  // Short sequences: only the ends can survive.
  CHECK(augment_keys({0, 1}, 2, AugmentationParams::level(3), rng) == std::vector<int64_t>{0, 1});
  CHECK(count_changed_keys({0, 3, 9}, {0, 4, 9}) == 2);
}

TEST_CASE("random r = 0.9 masks 90% of the frames", "[schedules]") {
  for (int64_t n : {224, 101, 1000}) {
    Rng rng(7);
    double masked = 0;
    const int draws = 2000;
    for (int i = 0; i < draws; ++i) {
      const auto keys = random_keys(n, 0.9, rng);
      require_valid(keys, n);
      masked += 1.0 - static_cast<double>(keys.size()) / n;
    }
    masked /= draws;
    INFO("N = " << n << " masked " << masked);
    CHECK(std::abs(masked - 0.9) <= 0.01);
  }
  Rng rng(3);
  CHECK(random_keys(5, 0.9, rng) == std::vector<int64_t>{0, 4});
  // Different draws differ, the same seed repeats.
  Rng a(9), b(9);
  CHECK(random_keys(224, 0.9, a) == random_keys(224, 0.9, b));
  CHECK(random_keys(224, 0.9, a) != random_keys(224, 0.9, a));
  CHECK_THROWS_WITH(random_keys(10, 1.0, rng), "random.ratio must be in [0, 1) (got 1)");
}

TEST_CASE("uniform and lafan1 give exactly the expected frames", "[schedules]") {
  CHECK(uniform_keys(23, 5) == std::vector<int64_t>{0, 5, 10, 15, 20, 22});
  CHECK(uniform_keys(21, 5) == std::vector<int64_t>{0, 5, 10, 15, 20});
  CHECK(uniform_keys(3, 1) == std::vector<int64_t>{0, 1, 2});
  // LaFAN1, n = 5 in a 16-frame window: context 0..9, target 15.
  CHECK(lafan1_keys(16) == std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 15});
  // n = 30 in the official n + 20 = 50-frame slice: target 40, frames 41..49 known.
  std::vector<int64_t> expected;
  for (int64_t t = 0; t < 10; ++t) expected.push_back(t);
  for (int64_t t = 40; t < 50; ++t) expected.push_back(t);
  CHECK(lafan1_keys(50, 30) == expected);
  CHECK_THROWS_WITH(lafan1_keys(20, 15),
                    "lafan1 schedule: a transition of 15 frames after 10 context frames needs at "
                    "least 26 frames, the sequence has 20");
}

TEST_CASE("production returns the clip's keys", "[schedules]") {
  rig::Clip clip;
  clip.name = "walk";
  clip.pose = torch::zeros({10, 3});
  clip.production_keys = {3, 7};
  CHECK(production_keys(clip) == std::vector<int64_t>{0, 3, 7, 9});
  ProductionSchedule schedule;
  Rng rng(0);
  ScheduleInput input;
  input.clip = &clip;
  CHECK(schedule.select(input, rng) == std::vector<int64_t>{0, 3, 7, 9});
  CHECK_THROWS_WITH(schedule.select(ScheduleInput{}, rng),
                    "the production schedule needs the clip (its production keys)");
  clip.production_keys.clear();
  CHECK_THROWS_WITH(production_keys(clip),
                    "clip 'walk' has no production keys (only curve files and generated clips do)");
}

TEST_CASE("Schedule registry: names, errors, augmentation wrapping", "[schedules]") {
  CHECK(schedule_names() ==
        std::vector<std::string>{"dba", "lafan1", "production", "random", "random_gap", "transition", "uniform"});
  ScheduleOptions o;
  o.name = "nope";
  CHECK_THROWS_WITH(make_schedule(o),
                    "unknown schedule 'nope' (known: dba, lafan1, production, random, random_gap, transition, uniform)");
  o.name = "transition";
  o.augmentation = 1;
  CHECK_THROWS_WITH(make_schedule(o), Catch::Contains("takes no augmentation"));
  o.augmentation = 0;
  o.name = "UNIFORM";
  o.interval = 4;
  const auto uniform = make_schedule(o);
  CHECK(uniform->name() == "uniform");
  CHECK(uniform->deterministic());
  Rng rng(0);
  ScheduleInput input;
  input.frames = 10;
  CHECK(uniform->select(input, rng) == std::vector<int64_t>{0, 4, 8, 9});

  o.name = "dba";
  o.augmentation = 2;
  const auto augmented = make_schedule(o);
  CHECK(augmented->name() == "dba");
  CHECK_FALSE(augmented->deterministic());
  CHECK(augmented->describe().find("augmentation(level 2") != std::string::npos);

  ScheduleOptions bad;
  bad.ratio = 1.5;
  bad.interval = 0;
  bad.augmentation = 4;
  CHECK_THROWS_WITH(make_schedule(bad),
                    "invalid schedule options: augmentation must be 0..3 (got 4); ratio must be in "
                    "[0, 1) (got 1.5); interval must be >= 1 (got 0)");
  CHECK_THROWS_WITH(ScheduleRegistry::instance().add("Random", "", nullptr),
                    "schedule 'Random' is already registered");

  // Every registered schedule passes the same checks on a held signal with production keys.
  std::vector<int64_t> boundaries;
  rig::Clip clip;
  clip.name = "held";
  clip.pose = held_signal(4, 5, boundaries).to(torch::kFloat);
  clip.production_keys = boundaries;
  ScheduleInput full;
  full.pose = clip.pose;
  full.clip = &clip;
  for (const auto& name : schedule_names()) {
    for (int level : {0, 2}) {
      ScheduleOptions so;
      so.name = name;
      so.augmentation = level;
      ScheduleOptions plain;
      plain.name = name;
      if (level > 0 && make_schedule(plain)->truncates()) continue;  // refused, see above
      const auto s = make_schedule(so);
      Rng r(42);
      INFO(s->describe());
      const auto keys = s->select(full, r);
      // A truncating schedule's sequence ends at its last keypose.
      require_valid(keys, s->truncates() ? keys.back() + 1 : clip.num_frames());
      if (s->deterministic()) {
        Rng r2(43);
        CHECK(s->select(full, r2) == s->select(full, r));
      }
    }
  }
}

TEST_CASE("Evaluation sets Algo / Rand / Prod from a held-out split", "[schedules]") {
  data::SyntheticOptions o;
  o.pose_dim = 80;
  o.min_frames = 100;
  o.max_frames = 200;
  const data::SyntheticCharacter ch(o);
  std::vector<rig::Clip> clips;
  for (const auto& c : ch.generate(0.05, 4, 2)) clips.push_back(c.clip);
  REQUIRE(clips.size() >= 20);
  const auto split = data::split_by_fraction(clips, 0.05, 1);
  REQUIRE(!split.test.empty());
  std::vector<torch::Tensor> train;
  for (int i : split.train) {
    train.push_back(
        rig::make_root_relative(clips[i].pose, clips[i].schema, clips[i].root_controller));
  }
  const auto norm = rig::Normalizer::fit(train, ch.schema());

  const auto algo = make_eval_set(EvalSetKind::kAlgo, clips, split.test, &norm);
  const auto rand = make_eval_set(EvalSetKind::kRand, clips, split.test, &norm);
  const auto prod = make_eval_set(EvalSetKind::kProd, clips, split.test, &norm);
  REQUIRE(algo.keys.size() == split.test.size());
  for (size_t j = 0; j < split.test.size(); ++j) {
    const auto& clip = clips[split.test[j]];
    const auto relative = rig::make_root_relative(clip.pose, clip.schema, clip.root_controller);
    CHECK(algo.keys[j] == dba_keyposes(norm.normalise(relative)));
    CHECK(prod.keys[j] == clip.production_keys);
    require_valid(rand.keys[j], clip.num_frames());
    const double masked = 1.0 - static_cast<double>(rand.keys[j].size()) / clip.num_frames();
    CHECK(std::abs(masked - 0.9) < 0.01);
  }
  CHECK(algo.schedule.rfind("dba(", 0) == 0);
  CHECK(rand.schedule == "random(ratio=0.9)");
  // Fixed seed: the same set again, also with the held-out clips listed in another order.
  CHECK(make_eval_set(EvalSetKind::kRand, clips, split.test, &norm).keys == rand.keys);
  std::vector<int> reversed(split.test.rbegin(), split.test.rend());
  const auto rand_rev = make_eval_set(EvalSetKind::kRand, clips, reversed, &norm);
  CHECK(rand_rev.keys.front() == rand.keys.back());
  CHECK(parse_eval_set_kind("Prod") == EvalSetKind::kProd);
  CHECK_THROWS_WITH(parse_eval_set_kind("test"),
                    "unknown evaluation set 'test' (known: algo, rand, prod)");
  rig::Clip bare = clips.front();
  bare.production_keys.clear();
  CHECK_THROWS_WITH(
      make_eval_set(EvalSetKind::kProd, {bare}, {0}),
      "clip '" + bare.name + "' has no production keys (only curve files and generated clips do)");
}

TEST_CASE("Quaternius curves: production gives the animator's keys; DBA against them",
          "[schedules]") {
  const std::string dir = aislib::testing::data_dir() + "/quaternius";
  data::LoadOptions lo;
  lo.prefer = "curves";
  const auto clips = data::load_clips({dir}, lo);
  REQUIRE(clips.size() == 24);
  std::vector<torch::Tensor> relative;
  for (const auto& c : clips) {
    relative.push_back(rig::make_root_relative(c.pose, c.schema, c.root_controller));
  }
  const auto norm = rig::Normalizer::fit(relative, clips.front().schema);
  ProductionSchedule production;
  KeyMatch total;
  for (const auto& c : clips) {
    INFO(c.source);
    const auto curves = io::read_curves(c.source);
    std::vector<int64_t> animator(curves.key_frames.begin(), curves.key_frames.end());
    Rng rng(0);
    ScheduleInput input = schedule_input(c, &norm);
    CHECK(production.select(input, rng) == finalize_keys(animator, c.num_frames()));
    CHECK(animator.front() == 0);
    CHECK(animator.back() == c.num_frames() - 1);
    total += match_keys(dba_keyposes(input.pose), animator, c.num_frames(), 1);
  }
  WARN("DBA vs Quaternius animator keys (±1 frame, 24 clips): precision "
       << total.precision() << " recall " << total.recall() << " (" << total.matched << " of "
       << total.reference << " keys, " << total.predicted << " DBA keys)");
  CHECK(total.reference > 0);
}

TEST_CASE("a training window takes the animator's keys inside it, and only its ends between two keys",
          "[schedules]") {
  rig::Clip clip;
  clip.name = "walk";
  clip.pose = torch::zeros({100, 3});
  clip.production_keys = {0, 10, 40, 99};
  ProductionSchedule schedule;
  Rng rng(0);
  auto window = torch::zeros({24, 3});
  // Frames 5..28 hold the key at 10: window frame 5.
  CHECK(train::window_keys(schedule, clip, 5, window, rng) == std::vector<int64_t>{0, 5, 23});
  // Frames 12..35 fall between the keys at 10 and 40.
  CHECK(train::window_keys(schedule, clip, 12, window, rng) == std::vector<int64_t>{0, 23});
}

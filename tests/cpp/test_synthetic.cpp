// The production-style animation generator: rig layout, determinism, curve structure, the
// write/read round trip, style statistics and DBA against the true block keys.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <set>

#include "aislib/core/error.h"
#include "aislib/data/synthetic.h"
#include "aislib/geometry/rotations.h"
#include "aislib/io/curves.h"
#include "aislib/rig/clip.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/schedule.h"
#include "support.h"

using namespace aislib;
using namespace aislib::data;

namespace {

std::string temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("aislib_test_synthetic_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir.string();
}

SyntheticCharacter small_character(int pose_dim = 120) {
  SyntheticOptions o;
  o.pose_dim = pose_dim;
  o.min_frames = 200;
  o.max_frames = 400;
  return SyntheticCharacter(o);
}

io::CurveClip continuous_only(const io::CurveClip& curves) {
  io::CurveClip out = curves;
  out.curves.clear();
  for (const auto& c : curves.curves) {
    if (c.data_path.find("ik_fk") == std::string::npos &&
        c.data_path.find("mouth_shape") == std::string::npos) {
      out.curves.push_back(c);
    }
  }
  return out;
}

}  // namespace

TEST_CASE("Synthetic rig: exact D, canonical layout, discrete attributes", "[synthetic]") {
  for (int d : {45, 50, 51, 120, 375, 596, 800}) {
    SyntheticOptions o;
    o.pose_dim = d;
    const SyntheticCharacter ch(o);
    INFO("D = " << d);
    CHECK(ch.schema().pose_dim() == d);
    CHECK(ch.schema().discrete_dim() == 5);
    CHECK(ch.schema() == rig::union_schema({ch.schema()}));
    REQUIRE(ch.root_controller() >= 0);
    CHECK(ch.schema().controllers()[ch.root_controller()].name == "Root");
  }
  SyntheticOptions full;
  const SyntheticCharacter ch(full);
  for (const char* c : {"Hips", "Head", "Index3.L", "LegIK.R", "Jaw", "Hair6", "Face"}) {
    CHECK(ch.schema().find_controller(c) >= 0);
  }
  SyntheticOptions bad;
  bad.pose_dim = 40;
  bad.min_frames = 1;
  bad.style.hold_prob = 2;
  CHECK_THROWS_WITH(SyntheticCharacter(bad),
                    "invalid synthetic options: pose_dim must be >= 45, the core body (got 40); "
                    "min_frames must be >= 2 and <= max_frames (got 1 and 960); style.hold_prob "
                    "must be in [0, 1] (got 2)");
  CHECK_THROWS_WITH(SyntheticStyle::preset("loose"),
                    "unknown synthetic style 'loose' (known: snappy, studio)");
}

TEST_CASE("Synthetic clips are deterministic by seed", "[synthetic]") {
  const auto ch = small_character();
  const auto a = ch.generate_clip("a", 7);
  const auto b = ch.generate_clip("a", 7);
  const auto c = ch.generate_clip("a", 8);
  CHECK(io::format_curves(a.curves) == io::format_curves(b.curves));
  CHECK(torch::equal(a.clip.pose, b.clip.pose));
  CHECK(torch::equal(a.clip.discrete, b.clip.discrete));
  CHECK(a.block_keys == b.block_keys);
  CHECK(io::format_curves(a.curves) != io::format_curves(c.curves));
  // The dataset does not depend on the number of threads.
  const auto one = ch.generate(0.01, 3, 1);
  const auto two = ch.generate(0.01, 3, 2);
  REQUIRE(one.size() == two.size());
  int64_t frames = 0;
  for (size_t i = 0; i < one.size(); ++i) {
    CHECK(io::format_curves(one[i].curves) == io::format_curves(two[i].curves));
    frames += one[i].clip.num_frames();
  }
  CHECK(frames >= static_cast<int64_t>(0.01 * 3600 * 24));
  CHECK(one.front().clip.name == "synth_00000");
}

TEST_CASE("Synthetic curves: keys, handles and the dense sequence", "[synthetic]") {
  const auto ch = small_character(200);
  const auto s = ch.generate_clip("c", 11, 600);
  const int64_t n = s.clip.num_frames();
  REQUIRE(n >= 600);
  CHECK(s.curves.num_frames() == n);
  CHECK(s.clip.pose.sizes() == torch::IntArrayRef({n, 200}));
  CHECK(s.clip.discrete.sizes() == torch::IntArrayRef({n, 5}));
  CHECK(s.block_keys.front() == 0);
  CHECK(s.block_keys.back() == n - 1);
  CHECK(s.clip.production_keys == s.block_keys);
  const std::set<int64_t> all(s.all_keys.begin(), s.all_keys.end());
  for (int64_t k : s.block_keys) CHECK(all.count(k) == 1);
  for (int64_t k : s.breakdown_keys) CHECK(all.count(k) == 1);
  CHECK(s.all_keys.size() > s.block_keys.size());

  std::map<io::KeyInterpolation, int> interpolations;
  for (const auto& c : s.curves.curves) {
    REQUIRE(c.keys.size() >= 2);
    CHECK(c.keys.front().frame == 0);
    CHECK(c.keys.back().frame == n - 1);
    for (size_t i = 0; i < c.keys.size(); ++i) {
      const auto& k = c.keys[i];
      ++interpolations[k.interpolation];
      CHECK(k.frame == std::round(k.frame));
      if (i + 1 < c.keys.size()) {
        // Handles stay inside their segment: no Blender handle correction is needed.
        const auto& next = c.keys[i + 1];
        CHECK(k.handle_right[0] > k.frame);
        CHECK(next.handle_left[0] < next.frame);
        CHECK(k.handle_right[0] <= next.handle_left[0] + 1e-12);
      }
    }
  }
  CHECK(interpolations[io::KeyInterpolation::kBezier] > 0);
  CHECK(interpolations[io::KeyInterpolation::kLinear] > 0);
  CHECK(interpolations[io::KeyInterpolation::kConstant] > 0);

  // The dense pose is the evaluation of the curves: rebuild one rotation slot independently.
  const auto& schema = s.clip.schema;
  const auto& slice = schema.slice("Head", "rotate");
  const std::string path = "pose.bones[\"Head\"].rotation_quaternion";
  torch::Tensor q = torch::empty({n, 4}, torch::kDouble);
  for (int j = 0; j < 4; ++j) {
    const auto* curve = io::find_curve(s.curves, path, j);
    REQUIRE(curve != nullptr);
    for (int64_t f = 0; f < n; ++f) q[f][j] = curve->evaluate(static_cast<double>(f));
  }
  const torch::Tensor sixd = geometry::quat_to_sixd(q / q.norm(2, -1, true));
  CHECK(torch::allclose(s.clip.pose.narrow(1, slice.offset, 6).to(torch::kDouble), sixd, 0, 1e-6));
  // Discrete values are integers in range and change only on block keys.
  const std::set<int64_t> blocks(s.block_keys.begin(), s.block_keys.end());
  const auto d = s.clip.discrete;
  CHECK(d.min().item<int64_t>() >= 0);
  CHECK(d.max().item<int64_t>() <= 7);
  for (int64_t f = 1; f < n; ++f) {
    if (!torch::equal(d[f], d[f - 1])) CHECK(blocks.count(f) == 1);
  }
}

TEST_CASE("Synthetic dataset: write and read back gives the same dense sequence", "[synthetic]") {
  const auto ch = small_character(596);
  const auto clips = ch.generate(0.01, 5, 2);
  const std::string dir = temp_dir("roundtrip");
  write_synthetic_dataset(dir, clips, ch.options(), 5, 2);
  const auto ds = read_synthetic_dataset(dir, 2);
  REQUIRE(ds.clips.size() == clips.size());
  CHECK(ds.seed == 5);
  CHECK(ds.schema == ch.schema());
  CHECK(ds.options.pose_dim == 596);
  for (size_t i = 0; i < clips.size(); ++i) {
    INFO(clips[i].clip.name);
    CHECK(ds.clips[i].name == clips[i].clip.name);
    CHECK(torch::allclose(ds.clips[i].pose, clips[i].clip.pose, 0, 1e-6));
    CHECK(torch::equal(ds.clips[i].discrete, clips[i].clip.discrete));
    CHECK(ds.clips[i].production_keys == clips[i].block_keys);
    CHECK(ds.all_keys[i] == clips[i].all_keys);
    CHECK(ds.clips[i].root_controller == ch.root_controller());
  }
  // The plain reader path: read_curves + rig::clip_from_curves lays the continuous curves out on
  // the same schema (minus the discrete attributes) with the same poses.
  const auto curves = io::read_curves(dir + "/" + clips[0].clip.name + ".keys.json");
  CHECK(curves == [&] {
    auto c = clips[0].curves;
    c.source = curves.source;
    return c;
  }());
  const auto plain = rig::clip_from_curves(continuous_only(curves));
  CHECK(plain.schema.pose_dim() == 596);
  CHECK(torch::allclose(plain.pose, clips[0].clip.pose, 0, 1e-6));
  // Same seed, written again: byte-identical files.
  const std::string again = temp_dir("roundtrip_again");
  write_synthetic_dataset(again, ch.generate(0.01, 5, 1), ch.options(), 5, 1);
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const auto name = entry.path().filename().string();
    INFO(name);
    CHECK(core::read_text_file(entry.path().string()) ==
          core::read_text_file((std::filesystem::path(again) / name).string()));
  }
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(again);
}

TEST_CASE("Synthetic style statistics: holds, overshoot, block gaps", "[synthetic]") {
  const auto ch = small_character(120);
  const auto clips = ch.generate(0.1, 9, 2);
  std::vector<rig::Clip> dense;
  std::vector<std::vector<int64_t>> all;
  for (const auto& c : clips) {
    dense.push_back(c.clip);
    all.push_back(c.all_keys);
  }
  const auto st = style_statistics(dense, all);
  WARN("held " << st.held_fraction << " outside frames " << st.outside_frames << " values "
               << st.outside_values << " mean gap " << st.mean_block_gap << " 5-10 share "
               << st.gap_5_10_share << " keys/block " << st.keys_per_block_key);
  CHECK(st.held_fraction > 0.15);
  CHECK(st.outside_frames > 0.05);
  CHECK(st.outside_values > 0);
  CHECK(st.mean_block_gap >= 5);
  CHECK(st.mean_block_gap <= 14);
  CHECK(st.gap_5_10_share > 0.6);
  CHECK(st.keys_per_block_key > 1.2);

  // A second character: the snappy style holds longer.
  SyntheticOptions o = ch.options();
  o.style = SyntheticStyle::preset("snappy");
  o.character_seed = 2;
  const auto snappy = SyntheticCharacter(o).generate(0.1, 9, 2);
  std::vector<rig::Clip> snappy_dense;
  for (const auto& c : snappy) snappy_dense.push_back(c.clip);
  CHECK(style_statistics(snappy_dense).held_fraction > st.held_fraction);
}

TEST_CASE("DBA recovers the true block keys of generated clips", "[synthetic]") {
  const auto ch = small_character(596);
  const auto clips = ch.generate(0.05, 21, 2);
  std::vector<torch::Tensor> relative;
  for (const auto& c : clips) {
    relative.push_back(rig::make_root_relative(c.clip.pose, c.clip.schema, c.clip.root_controller));
  }
  const auto norm = rig::Normalizer::fit(relative, ch.schema());
  schedules::KeyMatch total;
  for (size_t i = 0; i < clips.size(); ++i) {
    const auto keys = schedules::dba_keyposes(norm.normalise(relative[i]));
    total += schedules::match_keys(keys, clips[i].block_keys, clips[i].clip.num_frames(), 1);
  }
  WARN("DBA vs block keys (±1 frame): precision " << total.precision() << " recall "
                                                  << total.recall());
  CHECK(total.recall() >= 0.7);
}

// Hidden (run with "[synthetic-bench]"): the issue's throughput target, one hour at D = 596 on
// two threads in under a minute.
TEST_CASE("Synthetic: one hour at D = 596 (time printed)", "[.][synthetic-bench]") {
  const SyntheticCharacter ch;
  const auto start = std::chrono::steady_clock::now();
  const auto clips = ch.generate(1.0, 1, 2);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  int64_t frames = 0;
  for (const auto& c : clips) frames += c.clip.num_frames();
  WARN(clips.size() << " clips, " << frames << " frames in " << seconds << " s");
  CHECK(frames >= 24 * 3600);
}

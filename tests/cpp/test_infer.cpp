// In-betweening for animators: keys, exact keyposes, Euler continuity, retake locality, rig
// errors, the writers (BVH, curves, Maya .anim).
#include <filesystem>
#include <set>

#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/data/synthetic.h"
#include "aislib/geometry/rotations.h"
#include "aislib/infer/export.h"
#include "aislib/infer/inbetween.h"
#include "aislib/infer/input.h"
#include "aislib/infer/plot.h"
#include "aislib/io/maya_anim.h"
#include "aislib/models/builder.h"
#include "aislib/rig/curve_paths.h"
#include "model_checks.h"
#include "support.h"
#include "support_curves.h"

using namespace aislib;
namespace fs = std::filesystem;

namespace {

/// An untrained tiny checkpoint on the clip's rig, with statistics fitted on the clip.
std::string tiny_checkpoint(const rig::Clip& clip, const std::string& name) {
  torch::manual_seed(7);
  const auto config = testing::tiny_model_config();
  auto model = models::build_model(config, clip.schema);
  auto norm = rig::Normalizer::fit(
      {rig::make_root_relative(clip.pose, clip.schema, clip.root_controller)}, clip.schema);
  const auto path = (fs::temp_directory_path() / ("aislib_test_infer_" + name + ".ckpt")).string();
  models::save_checkpoint(path, *model, config, clip.schema, &norm);
  return path;
}

/// The first `frames` frames of a LaFAN1 clip.
io::BvhClip lafan1_cut(int frames) {
  auto bvh = io::read_bvh(testing::data_dir() + "/lafan1/ground1_subject5.bvh");
  bvh.motion.resize(static_cast<size_t>(frames) * bvh.num_channels());
  bvh.num_frames = frames;
  return bvh;
}

}  // namespace

TEST_CASE("keys are validated with clear messages", "[infer]") {
  CHECK_NOTHROW(infer::validate_keys({0, 5, 9}, 10));
  CHECK_THROWS_WITH(infer::validate_keys({3}, 10), "need at least 2 keyposes, got 1");
  CHECK_THROWS_WITH(infer::validate_keys({0, 7, 5}, 10),
                    "keyposes must be sorted and unique: 5 after 7");
  CHECK_THROWS_WITH(infer::validate_keys({0, 4, 4}, 10),
                    "keyposes must be sorted and unique: 4 after 4");
  CHECK_THROWS_WITH(infer::validate_keys({0, 10}, 10), "keypose 10 is out of range [0, 9]");
  CHECK_THROWS_WITH(infer::validate_keys({-1, 3}, 10), "keypose -1 is out of range [0, 9]");
  CHECK(infer::parse_key_list("0,12, 20 31") == std::vector<int64_t>{0, 12, 20, 31});
  CHECK_THROWS_WITH(infer::parse_key_list("0,1x"), "--keys: '1x' is not a frame number");
}

TEST_CASE("Euler unwrapping keeps the rotation and picks the nearest equivalent", "[infer]") {
  using geometry::EulerOrder;
  const double d2r = 3.14159265358979323846 / 180.0;
  for (auto order : {EulerOrder::kXYZ, EulerOrder::kXZY, EulerOrder::kYXZ, EulerOrder::kYZX,
                     EulerOrder::kZXY, EulerOrder::kZYX}) {
    const std::array<double, 3> a{170.0, 40.0, -175.0};
    const std::array<double, 3> ref{-160.0, 150.0, 170.0};
    const auto u = infer::unwrap_euler_degrees(a, ref);
    auto m0 =
        geometry::euler_to_matrix(torch::tensor({a[0], a[1], a[2]}, torch::kDouble) * d2r, order);
    auto m1 =
        geometry::euler_to_matrix(torch::tensor({u[0], u[1], u[2]}, torch::kDouble) * d2r, order);
    CHECK((m0 - m1).abs().max().item<double>() < 1e-12);
    // By hand: shifts alone give (-190, 40, 185), L1 distance 155; the other solution
    // (350, 140, 5) unwrapped is (-10, 140, 5), distance 325.
    CHECK(u == std::array<double, 3>{-190.0, 40.0, 185.0});
    const auto v = infer::unwrap_euler_degrees(a, {0.0, 130.0, 0.0});
    // Near (0, 130, 0): (-10, 140, 5) at distance 25 beats (170, 40, -175) at 435.
    CHECK(v == std::array<double, 3>{-10.0, 140.0, 5.0});
  }
  // A steady turn through ±180: the unwrapped track never jumps.
  std::array<double, 3> prev{175.0, 0.0, 0.0};
  for (double raw : {178.0, -179.0, -176.0}) {
    auto u = infer::unwrap_euler_degrees({raw, 0.0, 0.0}, prev);
    CHECK(std::abs(u[0] - prev[0]) < 4.0);
    prev = u;
  }
  CHECK(prev[0] == Approx(184.0));
}

TEST_CASE("infer keeps keyposes exactly and reads nothing but them", "[infer]") {
  auto bvh = lafan1_cut(48);
  auto clip = rig::clip_from_bvh(bvh, "cut.bvh");
  infer::Inbetweener model(tiny_checkpoint(clip, "keys"));
  const std::vector<int64_t> keys{4, 13, 20, 33, 41};
  auto r = model.infer(clip, keys);
  REQUIRE(r.clip.num_frames() == 48);
  REQUIRE(r.beta.defined());
  for (int64_t k : keys) CHECK(torch::equal(r.clip.pose[k], clip.pose[k]));
  // Outside the keypose span the first / last keypose is held.
  for (int64_t t : {0, 3}) CHECK(torch::equal(r.clip.pose[t], clip.pose[4]));
  for (int64_t t : {42, 47}) CHECK(torch::equal(r.clip.pose[t], clip.pose[41]));
  // In-betweens of the input never reach the model.
  auto scrambled = clip;
  scrambled.pose = clip.pose.clone();
  auto noise = torch::randn_like(scrambled.pose);
  for (int64_t k : keys) noise[k].zero_();
  scrambled.pose += noise;
  auto r2 = model.infer(scrambled, keys);
  CHECK(torch::allclose(r2.clip.pose, r.clip.pose, 0, 0));
  // The BVH's keypose rows are the source's rows, byte for byte.
  auto out = infer::result_to_bvh(r, &bvh);
  const int C = bvh.num_channels();
  for (int64_t k : keys) {
    CHECK(std::equal(out.motion.begin() + k * C, out.motion.begin() + (k + 1) * C,
                     bvh.motion.begin() + k * C));
  }
  // Euler continuity: no in-between jumps by more than 90 degrees on any rotation channel.
  double worst = 0;
  for (int64_t t = 1; t < 48; ++t) {
    for (int j = 0; j < static_cast<int>(out.joints.size()); ++j) {
      for (size_t c = 0; c < out.joints[j].channels.size(); ++c) {
        if (static_cast<int>(out.joints[j].channels[c]) < 3) continue;
        const int col = out.channel_offset(j) + static_cast<int>(c);
        worst = std::max(worst, std::abs(out.motion[t * C + col] - out.motion[(t - 1) * C + col]));
      }
    }
  }
  CHECK(worst < 90.0);
  // Written and read back, the BVH is the same clip.
  auto back = rig::clip_from_bvh(io::parse_bvh(io::format_bvh(out), "back.bvh"));
  CHECK((rig::joint_positions(back) - rig::joint_positions(r.clip)).abs().max().item<double>() <
        1e-2);
}

TEST_CASE("a retake with locality changes only the two segments next to the new key", "[infer]") {
  auto bvh = lafan1_cut(60);
  auto clip = rig::clip_from_bvh(bvh, "cut.bvh");
  infer::Inbetweener model(tiny_checkpoint(clip, "retake"));
  const std::vector<int64_t> keys{0, 10, 25, 40, 59};
  auto first = model.infer(clip, keys);
  infer::Fix fix{32, clip.pose[32].clone(), {}};
  CHECK(infer::retake_segments({0, 10, 25, 32, 40, 59}, {32}, 60) ==
        std::vector<std::pair<int64_t, int64_t>>{{26, 40}});
  auto local = model.retake(clip, first, {fix}, true);
  CHECK(local.keys == std::vector<int64_t>{0, 10, 25, 32, 40, 59});
  auto changed = (local.clip.pose - first.clip.pose).abs().amax(1) > 0;  // [N]
  for (int64_t t = 0; t < 60; ++t) {
    INFO("frame " << t);
    if (t <= 25 || t >= 40) CHECK_FALSE(changed[t].item<bool>());
  }
  CHECK(changed.narrow(0, 26, 14).any().item<bool>());
  CHECK(torch::equal(local.clip.pose[32], clip.pose[32]));
  // Without locality the Bi-LSTM sees the new key everywhere: frames far away move too.
  auto global = model.retake(clip, first, {fix}, false);
  CHECK(
      ((global.clip.pose - first.clip.pose).abs().amax(1) > 0).narrow(0, 1, 9).any().item<bool>());
  // Locality splices the full re-inference inside the segments.
  CHECK(torch::equal(local.clip.pose.narrow(0, 26, 14), global.clip.pose.narrow(0, 26, 14)));
  CHECK_THROWS_WITH(model.retake(clip, first, {infer::Fix{60, clip.pose[0], {}}}, true),
                    "fixed frame 60 is out of range [0, 59]");
}

TEST_CASE("a rig that does not match the checkpoint is named", "[infer]") {
  auto bvh = lafan1_cut(20);
  auto clip = rig::clip_from_bvh(bvh, "cut.bvh");
  infer::Inbetweener model(tiny_checkpoint(clip, "rig"));
  auto renamed = bvh;
  renamed.joints[3].name = "Tail";
  auto other = rig::clip_from_bvh(renamed, "renamed.bvh");
  CHECK_THROWS_WITH(model.infer(other, {0, 19}),
                    "the rig does not match the checkpoint's schema: missing controllers: " +
                        bvh.joints[3].name +
                        "; extra controllers: Tail (the input has 22 controllers, the checkpoint "
                        "22; the first that differs: 'Tail', the input's controller 3, which the "
                        "checkpoint's rig lacks)");
}

TEST_CASE("curves: discrete attributes are held, keys-only follows beta, files read back",
          "[infer]") {
  data::SyntheticOptions so;
  so.pose_dim = 48;
  so.min_frames = 40;
  so.max_frames = 60;
  data::SyntheticCharacter character(so);
  auto sc = character.generate_clip("c", 3);
  const auto& clip = sc.clip;
  REQUIRE(clip.schema.discrete_dim() > 0);
  infer::Inbetweener model(tiny_checkpoint(clip, "curves"));
  auto r = model.infer(clip, sc.block_keys);
  // out.discrete[t] = discrete[l(t)]
  size_t k = 0;
  for (int64_t t = 0; t < clip.num_frames(); ++t) {
    while (k + 1 < sc.block_keys.size() && sc.block_keys[k + 1] <= t) ++k;
    CHECK(torch::equal(r.clip.discrete[t], clip.discrete[sc.block_keys[k]]));
  }
  auto dense = infer::result_to_curves(r, &sc.curves);
  CHECK(dense.key_frames.size() == static_cast<size_t>(clip.num_frames()));
  infer::ExportOptions eo;
  eo.keys_only = true;
  auto sparse = infer::result_to_curves(r, &sc.curves, eo);
  const auto expected = infer::synthesis_frames(r, 0.5);
  CHECK(sparse.key_frames == std::vector<int>(expected.begin(), expected.end()));
  auto mean_beta = r.beta.mean(1);
  for (int f : sparse.key_frames) {
    const bool is_key = std::binary_search(sc.block_keys.begin(), sc.block_keys.end(), f);
    CHECK((is_key || mean_beta[f].item<float>() > 0.5f));
  }
  // Keyposes keep the input curves' values; the file reads back into the same clip.
  auto back = io::parse_curves(io::format_curves(dense), "dense.keys.json");
  auto back_clip = rig::clip_from_curves(back, &clip.schema);
  for (int64_t key : sc.block_keys) {
    CHECK((back_clip.pose[key] - clip.pose[key]).abs().max().item<float>() < 1e-5f);
  }
  CHECK((back_clip.pose - r.clip.pose).abs().max().item<float>() < 1e-4f);
}

TEST_CASE("Maya .anim: time units and the written grammar", "[infer]") {
  CHECK(io::maya_time_unit(24) == "film");
  CHECK(io::maya_time_unit(30) == "ntsc");
  CHECK(io::maya_time_unit(60) == "ntscf");
  CHECK_THROWS_WITH(io::maya_time_unit(23.976), ".anim: Maya has no time unit for 23.976 fps");
  io::AnimFile f;
  f.fps = 30;
  f.end_time = 2;
  io::AnimCurve c;
  c.node = "Hips";
  c.attr_path = "rotate.rotateX";
  c.attr_name = "rotateX";
  c.output = io::AnimOutput::kAngular;
  c.keys = {{0, 1.5, "linear", "linear", false}, {2, -0.25, "spline", "spline", true}};
  f.curves.push_back(c);
  CHECK(io::format_maya_anim(f) ==
        "animVersion 1.1;\nmayaVersion 2020;\ntimeUnit ntsc;\nlinearUnit cm;\nangularUnit "
        "deg;\nstartTime 0;\n"
        "endTime 2;\nanim rotate.rotateX rotateX Hips 0 1 0;\nanimData {\n  input time;\n  output "
        "angular;\n"
        "  weighted 0;\n  preInfinity constant;\n  postInfinity constant;\n  keys {\n"
        "    0 1.5 linear linear 1 1 0;\n    2 -0.25 spline spline 1 1 1;\n  }\n}\n");
  f.curves[0].keys[1].time = 0;
  CHECK_THROWS_WITH(io::format_maya_anim(f), ".anim: curve Hips.rotate.rotateX: keys out of order");
}

TEST_CASE("the curve plot of ais run is written through plot.py", "[infer]") {
  auto bvh = lafan1_cut(40);
  auto clip = rig::clip_from_bvh(bvh, "cut.bvh");
  const auto ckpt = tiny_checkpoint(clip, "plot");
  const auto png = (fs::temp_directory_path() / "aislib_test_infer_curves.png").string();
  auto pose = clip.pose.clone();
  infer::plot_sequence_curves(ckpt, pose, {0, 15, 39}, "test", png, 2);
  REQUIRE(fs::is_regular_file(png));
  CHECK(fs::file_size(png) > 10000);  // a 900x~600 figure with curves, not an empty canvas
  const auto data = nlohmann::json::parse(core::read_text_file(png + ".json"));
  CHECK(data["dims"].size() == 2);
  CHECK(data["keys"] == nlohmann::json({0, 15, 39}));
  CHECK(data["dims"][0]["beta"].size() == 40);
}

TEST_CASE("object-level curves survive reading, in-betweening and writing back",
          "[infer][curves]") {
  const auto dir = testing::temp_dir("aislib_test_infer", "object");
  for (bool euler : {true, false}) {
    INFO("object rotation " << (euler ? "rotation_euler" : "rotation_quaternion"));
    const std::string input = dir + (euler ? "/euler.keys.json" : "/quaternion.keys.json");
    io::write_curves(testing::object_action("Walk", 32, 0.3, euler), input);
    const auto curves = io::read_curves(input);
    const auto clip = rig::clip_from_curves(curves);
    const int object = clip.schema.find_controller(rig::kObjectController);
    REQUIRE(object >= 0);
    const auto ckpt = tiny_checkpoint(clip, euler ? "object_euler" : "object_quaternion");
    infer::Inbetweener model(ckpt);
    const auto& keys = clip.production_keys;
    REQUIRE(keys == std::vector<int64_t>{0, 6, 13, 21, 31});
    const auto result = model.infer(clip, keys);

    // Through `ais infer`: the .keys.json writer puts the object's curves on the object.
    const std::string output = dir + "/out.keys.json";
    REQUIRE(testing::run_ais({"--log-level", "off", "infer", "--model", ckpt, "--input", input,
                              "--out", output}) == 0);
    const auto out = io::read_curves(output);
    const std::vector<std::string> object_paths = {
        "location", euler ? "rotation_euler" : "rotation_quaternion", "scale"};
    for (const auto& c : out.curves) {
      CHECK(c.data_path.find(rig::kObjectController) == std::string::npos);
      CHECK(c.keys.size() == 32u);  // dense: a key on every frame
    }
    for (const auto& path : object_paths) {
      const int width = path == "rotation_quaternion" ? 4 : 3;
      CHECK(io::find_curve(out, path, width) == nullptr);
      for (int i = 0; i < width; ++i) {
        const auto* written = io::find_curve(out, path, i);
        const auto* source = io::find_curve(curves, path, i);
        REQUIRE(written != nullptr);
        CHECK(written->group == std::optional<std::string>("Object Transforms"));
        // Keyposes keep the input's values.
        for (int64_t k : keys) {
          CHECK(std::abs(written->evaluate(static_cast<double>(k)) -
                         source->evaluate(static_cast<double>(k))) < 1e-6);
        }
      }
    }
    CHECK(io::find_curve(out, euler ? "rotation_quaternion" : "rotation_euler", 0) == nullptr);
    // Read back, the object's transform is the in-betweened one on every frame.
    const auto back = rig::clip_from_curves(out, &clip.schema);
    double worst = 0;
    for (const auto& attr : clip.schema.controllers()[object].attributes) {
      const auto& s = clip.schema.slice(rig::kObjectController, attr.name);
      worst = std::max(worst, (back.pose.narrow(1, s.offset, s.width) -
                               result.clip.pose.narrow(1, s.offset, s.width))
                                  .abs()
                                  .max()
                                  .item<double>());
    }
    CHECK(worst < 1e-6);
    // The in-betweens moved off the keyposes' values (the object is animated, not held).
    const auto& t = clip.schema.slice(rig::kObjectController, "translate");
    CHECK((result.clip.pose[3].narrow(0, t.offset, 3) - result.clip.pose[0].narrow(0, t.offset, 3))
              .abs()
              .max()
              .item<float>() > 1e-3f);
  }
  fs::remove_all(dir);
}

#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "aislib/core/error.h"
#include "aislib/io/curves.h"
#include "support_curves.h"
#include "support_files.h"

using namespace aislib::io;
namespace fs = std::filesystem;
using aislib::core::ErrorClass;
using aislib::core::ParseError;

namespace {

std::vector<std::string> quaternius_key_files() {
  const fs::path root = fs::path(aislib::testing::data_dir()) / "quaternius";
  std::vector<std::string> files;
  for (const char* rig : {"Male_Casual", "Female_Casual"}) {
    const fs::path dir = root / rig;
    if (!fs::is_directory(dir)) {
      FAIL("quaternius data missing: " << dir.string());
    }
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::string name = entry.path().filename().string();
      if (name.size() > 10 && name.substr(name.size() - 10) == ".keys.json") {
        files.push_back(entry.path().string());
      }
    }
  }
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() == 24);
  return files;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// --- Independent Bézier reference: de Casteljau subdivision with bisection on x. ---------------
// Shares nothing with the library's solver (power/Bernstein evaluation + Newton) except the
// definition of the curve, including Blender's handle correction re-derived here.
struct P {
  double x, y;
};
P mid(P a, P b) { return {0.5 * (a.x + b.x), 0.5 * (a.y + b.y)}; }

// Shortens a handle towards its key, keeping its direction, so its x-extent is at most len.
void clamp_handle(P key, P& handle, double len) {
  const double dx = std::fabs(handle.x - key.x);
  if (dx > len) {
    const double s = len / dx;
    handle = {key.x + s * (handle.x - key.x), key.y + s * (handle.y - key.y)};
  }
}

double reference_bezier(P p0, P p1, P p2, P p3, double x) {
  p1.x = std::max(p1.x, p0.x);
  p2.x = std::min(p2.x, p3.x);
  const double len = p3.x - p0.x;
  clamp_handle(p0, p1, len);
  clamp_handle(p3, p2, len);
  // x is monotone, so the half whose end points bracket x holds the answer.
  for (int i = 0; i < 200 && p3.x - p0.x > 1e-13; ++i) {
    const P a = mid(p0, p1), b = mid(p1, p2), c = mid(p2, p3);
    const P d = mid(a, b), e = mid(b, c), m = mid(d, e);
    if (x <= m.x) {
      p1 = a;
      p2 = d;
      p3 = m;
    } else {
      p0 = m;
      p1 = e;
      p2 = c;
    }
  }
  const double t = p3.x > p0.x ? (x - p0.x) / (p3.x - p0.x) : 0.5;
  return p0.y + t * (p3.y - p0.y);
}

CurveKey key(double frame, double value, KeyInterpolation interpolation,
             std::array<double, 2> left = {0, 0}, std::array<double, 2> right = {0, 0}) {
  CurveKey k;
  k.frame = frame;
  k.value = value;
  k.interpolation = interpolation;
  k.handle_left = left;
  k.handle_right = right;
  return k;
}

// A curve in the file's schema; {KEY1} and {KEY2} are replaced by the tests.
const std::string kKey0 =
    R"({"frame": 0, "value": 1.0, "interpolation": "LINEAR", "handle_left": [-1, 1], )"
    R"("handle_right": [1, 1]})";
const std::string kKey1 =
    R"({"frame": 4, "value": 2.0, "interpolation": "BEZIER", "handle_left": [3, 2], )"
    R"("handle_right": [5, 2], "handle_left_type": "FREE", "handle_right_type": "FREE", )"
    R"("easing": "AUTO"})";

std::string clip_text(const std::string& key1 = kKey1, const std::string& curve_extra = "",
                      const std::string& top_extra = "") {
  return R"({"action": "Test", "fps": 24.0, "frame_range": [0, 10], )" + top_extra +
         R"("fcurves": [{"data_path": "pose.bones[\"Hips\"].location", "array_index": 0, )" +
         curve_extra + R"("extrapolation": "CONSTANT", "keyframes": [)" + kKey0 + ", " + key1 +
         "]}]}";
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

std::string parse_error_message(const std::string& text) {
  try {
    parse_curves(text, "bad.json");
  } catch (const ParseError& e) {
    CHECK(e.error_class() == ErrorClass::kParse);
    CHECK(e.file() == "bad.json");
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("constant and linear segments follow the left key", "[curves]") {
  FCurve c;
  c.keys = {key(0, 1, KeyInterpolation::kLinear), key(10, 3, KeyInterpolation::kConstant),
            key(20, -1, KeyInterpolation::kLinear), key(30, 4, KeyInterpolation::kLinear)};
  CHECK(c.evaluate(0) == 1);
  CHECK(c.evaluate(5) == Approx(2).margin(1e-15));
  CHECK(c.evaluate(2.5) == Approx(1.5).margin(1e-15));
  CHECK(c.evaluate(10) == 3);
  CHECK(c.evaluate(15) == 3);
  CHECK(c.evaluate(19.9) == 3);  // CONSTANT holds until the next key
  CHECK(c.evaluate(20) == -1);
  CHECK(c.evaluate(22) == Approx(0).margin(1e-15));  // -1 + 5 * 2/10
  // Within 1e-4 frames of a key Blender returns the key itself.
  CHECK(c.evaluate(20 + 5e-5) == -1);
  CHECK(c.evaluate(20 - 5e-5) == -1);
  CHECK(c.evaluate(20 + 2e-4) == Approx(-1 + 5 * 2e-4 / 10).margin(1e-14));

  const std::vector<double> s = sample(c, 9, 11);
  REQUIRE(s.size() == 3);
  CHECK(s[0] == Approx(2.8).margin(1e-15));
  CHECK(s[1] == 3);
  CHECK(s[2] == 3);
  CHECK(sample(c, 3, 2).empty());
  CHECK_THROWS_AS(c.evaluate(std::nan("")), aislib::core::DataError);
  CHECK_THROWS_AS(c.evaluate(INFINITY), aislib::core::DataError);
}

TEST_CASE("extrapolation CONSTANT holds the end values", "[curves]") {
  FCurve c;
  c.extrapolation = CurveExtrapolation::kConstant;
  c.keys = {key(0, 1, KeyInterpolation::kLinear),
            key(10, 3, KeyInterpolation::kBezier, {8, 5}, {12, 7})};
  CHECK(c.evaluate(-5) == 1);
  CHECK(c.evaluate(-1e6) == 1);
  CHECK(c.evaluate(30) == 3);
}

TEST_CASE("extrapolation LINEAR extends by the end key's interpolation", "[curves]") {
  FCurve c;
  c.extrapolation = CurveExtrapolation::kLinear;
  // First key LINEAR: line through the first two keys, slope (3 - 1) / 10.
  // Last key BEZIER: direction of its right handle, slope (-2 - -1) / (22 - 20).
  c.keys = {key(0, 1, KeyInterpolation::kLinear), key(10, 3, KeyInterpolation::kLinear),
            key(20, -1, KeyInterpolation::kBezier, {18, 0}, {22, -2})};
  CHECK(c.evaluate(-5) == Approx(0).margin(1e-15));
  CHECK(c.evaluate(-10) == Approx(-1).margin(1e-15));
  CHECK(c.evaluate(30) == Approx(-6).margin(1e-15));

  // Last key LINEAR: line through the last two keys, slope (-1 - 3) / 10.
  c.keys[2].interpolation = KeyInterpolation::kLinear;
  CHECK(c.evaluate(25) == Approx(-3).margin(1e-15));
  // An end key with CONSTANT interpolation holds its value even with LINEAR extrapolation.
  c.keys[2].interpolation = KeyInterpolation::kConstant;
  CHECK(c.evaluate(25) == -1);
  c.keys[0].interpolation = KeyInterpolation::kConstant;
  CHECK(c.evaluate(-5) == 1);

  // First key BEZIER: direction of its left handle, slope (1 - 0.5) / (0 - -1).
  c.keys[0] = key(0, 1, KeyInterpolation::kBezier, {-1, 0.5}, {1, 1.5});
  CHECK(c.evaluate(-4) == Approx(-1).margin(1e-15));
  // A handle on the key's own frame gives no direction: the value is held.
  c.keys[0].handle_left = {0, 7};
  CHECK(c.evaluate(-4) == 1);
}

TEST_CASE("extrapolation of a single-key curve", "[curves]") {
  FCurve c;
  c.extrapolation = CurveExtrapolation::kLinear;
  c.keys = {key(5, 2, KeyInterpolation::kBezier, {3, 1}, {6, 4})};
  CHECK(c.evaluate(5) == 2);
  CHECK(c.evaluate(1) == Approx(0).margin(1e-15));      // left handle slope 0.5
  CHECK(c.evaluate(7) == Approx(6).margin(1e-15));      // right handle slope 2
  c.keys[0].interpolation = KeyInterpolation::kLinear;  // no neighbour: constant
  CHECK(c.evaluate(1) == 2);
  CHECK(c.evaluate(9) == 2);
  c.extrapolation = CurveExtrapolation::kConstant;
  c.keys[0].interpolation = KeyInterpolation::kBezier;
  CHECK(c.evaluate(1) == 2);
  CHECK(c.evaluate(9) == 2);

  FCurve empty;
  CHECK_THROWS_AS(empty.evaluate(0), aislib::core::DataError);
}

TEST_CASE("bezier segments match hand-computed values", "[curves]") {
  // Handles at thirds of a straight line give y = x.
  CHECK(bezier_value_at({0, 0}, {1, 1}, {2, 2}, {3, 3}, 1.7) == Approx(1.7).margin(1e-12));
  // p = (0,0) (1,0) (1,1) (2,1): x(u) = 3u - 3u^2 + 2u^3, y(u) = 3u^2 - 2u^3.
  // u = 1/2 -> (1, 1/2); u = 1/4 -> (0.59375, 0.15625).
  CHECK(bezier_value_at({0, 0}, {1, 0}, {1, 1}, {2, 1}, 1.0) == Approx(0.5).margin(1e-12));
  CHECK(bezier_value_at({0, 0}, {1, 0}, {1, 1}, {2, 1}, 0.59375) == Approx(0.15625).margin(1e-12));
  CHECK(bezier_value_at({0, 0}, {1, 0}, {1, 1}, {2, 1}, -1) == 0);
  CHECK(bezier_value_at({0, 0}, {1, 0}, {1, 1}, {2, 1}, 3) == 1);

  FCurve c;
  c.keys = {key(0, 0, KeyInterpolation::kBezier, {-1, 0}, {1, 0}),
            key(2, 1, KeyInterpolation::kBezier, {1, 1}, {3, 1})};
  CHECK(c.evaluate(0) == 0);
  CHECK(c.evaluate(2) == 1);
  CHECK(c.evaluate(1) == Approx(0.5).margin(1e-12));
  CHECK(c.evaluate(0.59375) == Approx(0.15625).margin(1e-12));

  // Blender's shortcut: a segment whose values and handles all lie within FLT_EPSILON of each
  // other evaluates to its first value.
  FCurve flat;
  flat.keys = {key(0, 1.0, KeyInterpolation::kBezier, {-1, 1.0}, {3, 1.0 + 1e-7}),
               key(10, 1.0 + 5e-8, KeyInterpolation::kBezier, {7, 1.0 + 1e-7}, {11, 1.0})};
  CHECK(flat.evaluate(5) == 1.0);
  flat.keys[1].value = 1.0 + 5e-7;
  CHECK(flat.evaluate(5) > 1.0);
}

TEST_CASE("handles that overshoot the next key are corrected into a function", "[curves]") {
  // Right handle of key 0 reaches x = 30, left handle of key 1 reaches x = -10, on a 10-frame
  // segment. Blender scales each to x-length 10 along its direction: (10, 1) and (0, 1).
  const std::array<double, 2> p0{0, 0}, p1{30, 3}, p2{-10, 1}, p3{10, 1};
  // Uncorrected, x(u) folds back: x(0.5) = 8.75 > x(0.9) = 5.67.
  auto raw_x = [&](double u) {
    const double v = 1 - u;
    return 3 * v * v * u * p1[0] + 3 * v * u * u * p2[0] + u * u * u * p3[0];
  };
  REQUIRE(raw_x(0.5) > raw_x(0.9));
  // Corrected: x(u) = 5 + 40 (u - 1/2)^3 and y(u) = 1 - (1 - u)^3.
  auto expected = [](double frame) {
    const double u = 0.5 + std::cbrt((frame - 5) / 40);
    return 1 - std::pow(1 - u, 3);
  };
  FCurve c;
  c.keys = {key(0, 0, KeyInterpolation::kBezier, {-1, 0}, p1),
            key(10, 1, KeyInterpolation::kBezier, p2, {11, 1})};
  CHECK(c.evaluate(5) == Approx(0.875).margin(1e-12));
  CHECK(c.evaluate(6) == Approx(expected(6)).margin(1e-12));
  CHECK(c.evaluate(1.5) == Approx(expected(1.5)).margin(1e-12));
  double previous = -1;
  for (int i = 0; i <= 1000; ++i) {
    const double frame = i * 0.01;
    const double y = c.evaluate(frame);
    REQUIRE(std::isfinite(y));
    CHECK(y >= previous - 1e-12);  // y(u) and x(u) both increase: y(frame) is monotone
    CHECK(y == Approx(expected(frame)).margin(1e-5));  // cube root is ill-conditioned at u = 1/2
    CHECK(y == Approx(reference_bezier({p0[0], p0[1]}, {p1[0], p1[1]}, {p2[0], p2[1]},
                                       {p3[0], p3[1]}, frame))
                   .margin(1e-5));
    previous = y;
  }
  // A handle on the wrong side of its key is moved onto the key's frame, as Blender does.
  CHECK(bezier_value_at({0, 0}, {-5, 0}, {1, 1}, {2, 1}, 1.0) ==
        Approx(bezier_value_at({0, 0}, {0, 0}, {1, 1}, {2, 1}, 1.0)).margin(1e-15));
}

TEST_CASE("every quaternius keys file parses and matches its key_frames_union", "[curves]") {
  for (const std::string& path : quaternius_key_files()) {
    INFO(path);
    const CurveClip clip = read_curves(path);
    const nlohmann::json raw = nlohmann::json::parse(slurp(path));
    CHECK(clip.name == raw["action"].get<std::string>());
    CHECK(clip.source == path);
    CHECK(clip.fps == 24.0);
    CHECK(clip.curves.size() == raw["fcurves"].size());

    std::vector<int> union_frames;
    for (const auto& f : raw["key_frames_union"]) {
      union_frames.push_back(static_cast<int>(std::lround(f.get<double>())) - clip.frame_start);
    }
    CHECK(clip.key_frames == union_frames);
    REQUIRE(!clip.key_frames.empty());
    CHECK(clip.key_frames.front() == 0);
    CHECK(clip.key_frames.back() == clip.num_frames() - 1);

    const int start = raw["frame_range"][0].get<int>(), end = raw["frame_range"][1].get<int>();
    CHECK(clip.num_frames() == end - start + 1);
    // The baked BVH beside it covers the same frames.
    std::string bvh_path = path.substr(0, path.size() - 10) + ".bvh";
    const std::string bvh = slurp(bvh_path);
    const size_t at = bvh.find("Frames:");
    REQUIRE(at != std::string::npos);
    CHECK(std::stoi(bvh.substr(at + 7)) == clip.num_frames());

    const auto values = sample_clip(clip);
    REQUIRE(values.size() == clip.curves.size());
    for (const auto& v : values) CHECK(v.size() == static_cast<size_t>(clip.num_frames()));
    const FCurve* hips = find_curve(clip, clip.curves[0].data_path, clip.curves[0].array_index);
    CHECK(hips == &clip.curves[0]);
    CHECK(find_curve(clip, "no.such.path", 0) == nullptr);
  }
}

TEST_CASE("quaternius curves: exact at keys, match de Casteljau between keys", "[curves]") {
  size_t segments = 0, flat_segments = 0, samples = 0, key_mismatches = 0;
  double max_error = 0, max_flat_error = 0;
  std::string worst;
  for (const std::string& path : quaternius_key_files()) {
    const CurveClip clip = read_curves(path);
    for (const FCurve& curve : clip.curves) {
      for (size_t k = 0; k < curve.keys.size(); ++k) {
        if (curve.evaluate(curve.keys[k].frame) != curve.keys[k].value) ++key_mismatches;
        if (k + 1 == curve.keys.size()) continue;
        const CurveKey& a = curve.keys[k];
        const CurveKey& b = curve.keys[k + 1];
        REQUIRE(a.interpolation == KeyInterpolation::kBezier);  // all shipped keys are Bézier
        ++segments;
        // Blender returns the first value for a segment whose four y lie within FLT_EPSILON; the
        // exact curve differs from that by less than FLT_EPSILON there.
        const bool flat = std::fabs(a.value - b.value) < 1.1920929e-7 &&
                          std::fabs(a.handle_right[1] - b.handle_left[1]) < 1.1920929e-7 &&
                          std::fabs(b.handle_left[1] - b.value) < 1.1920929e-7;
        flat_segments += flat;
        const double len = b.frame - a.frame;
        for (int i = 1; i < 40; ++i) {
          const double frame = a.frame + len * i / 40.0;
          const double got = curve.evaluate(frame);
          const double want =
              reference_bezier({a.frame, a.value}, {a.handle_right[0], a.handle_right[1]},
                               {b.handle_left[0], b.handle_left[1]}, {b.frame, b.value}, frame);
          ++samples;
          if (flat) {
            max_flat_error = std::max(max_flat_error, std::fabs(got - want));
            continue;
          }
          if (!(std::fabs(got - want) <= max_error)) {
            max_error = std::fabs(got - want);
            worst = path + " " + curve.data_path + "[" + std::to_string(curve.array_index) +
                    "] frame " + std::to_string(frame);
          }
        }
      }
    }
  }
  INFO("worst: " << worst << " error " << max_error << "; flat segments " << flat_segments
                 << " error " << max_flat_error);
  CHECK(key_mismatches == 0);
  CHECK(segments > 5000);
  CHECK(samples == segments * 39);
  CHECK(flat_segments > 0);
  CHECK(flat_segments < segments);
  CHECK(max_error < 1e-10);      // the two solvers agree to rounding
  CHECK(max_flat_error < 1e-6);  // Blender's flat shortcut: within FLT_EPSILON of the curve
}

TEST_CASE("quaternius keys files survive read -> write -> read unchanged", "[curves]") {
  const fs::path dir = fs::temp_directory_path() / ("aislib_curves_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (const std::string& path : quaternius_key_files()) {
    INFO(path);
    const CurveClip clip = read_curves(path);
    const std::string text = format_curves(clip);
    // The writer reproduces the exporter's file byte for byte.
    CHECK(text == slurp(path));
    const std::string copy = (dir / fs::path(path).filename()).string();
    write_curves(clip, copy);
    CurveClip again = read_curves(copy);
    CHECK(again.source == copy);
    again.source = clip.source;
    CHECK(again == clip);
    CHECK(format_curves(again) == text);
  }
  fs::remove_all(dir);
}

TEST_CASE("hand-built clips round-trip, including optional fields", "[curves]") {
  CurveClip clip;
  clip.name = "Hand";
  clip.fps = 30;
  clip.frame_start = 3;
  clip.frame_end = 9;
  FCurve a;
  a.data_path = "pose.bones[\"Foot.L\"].location";
  a.array_index = 2;
  a.group = "Foot.L";
  a.extrapolation = CurveExtrapolation::kLinear;
  a.keys = {key(3, 0.1, KeyInterpolation::kConstant, {2, 0.1}, {4, 0.1}),
            key(5.6, -1e-7, KeyInterpolation::kLinear, {5, 0}, {6, 0}),
            key(9, 1.0 / 3.0, KeyInterpolation::kBezier, {8, 0.3}, {10, 0.4})};
  a.keys[2].handle_left_type = "VECTOR";
  a.keys[2].easing = "EASE_IN";
  clip.curves = {a};
  clip.key_frames = curve_key_frames(clip.curves, clip.frame_start);
  CHECK(clip.key_frames == std::vector<int>{0, 3, 6});  // 5.6 rounds to 6

  const CurveClip again = parse_curves(format_curves(clip), clip.source);
  CHECK(again == clip);
  CHECK(again.curves[0].group.value() == "Foot.L");
  CHECK(again.curves[0].keys[1].handle_left_type.empty());

  CurveClip bad = clip;
  bad.curves[0].keys[1].value = std::nan("");
  CHECK_THROWS_AS(format_curves(bad), aislib::core::DataError);
  bad = clip;
  std::swap(bad.curves[0].keys[0], bad.curves[0].keys[1]);
  CHECK_THROWS_WITH(format_curves(bad), Catch::Contains("out of order"));
}

TEST_CASE("malformed curve files name the JSON path of the bad value", "[curves]") {
  REQUIRE_NOTHROW(parse_curves(clip_text(), "ok.json"));
  const CurveClip ok = parse_curves(clip_text(), "ok.json");
  CHECK(ok.key_frames == std::vector<int>{0, 4});

  CHECK(parse_error_message(replaced(clip_text(), R"("value": 2.0, )", "")) ==
        "bad.json:0: fcurves[0].keyframes[1].value: missing required field");
  CHECK(parse_error_message(replaced(clip_text(), R"("action": "Test", )", "")) ==
        "bad.json:0: action: missing required field");
  CHECK(parse_error_message(replaced(clip_text(), R"("value": 2.0)", R"("value": "2.0")")) ==
        "bad.json:0: fcurves[0].keyframes[1].value: expected a number, got string");
  CHECK(parse_error_message(
            replaced(clip_text(), R"("handle_right": [5, 2])", R"("handle_right": [5, true])")) ==
        "bad.json:0: fcurves[0].keyframes[1].handle_right[1]: expected a number, got boolean");
  CHECK(parse_error_message(
            replaced(clip_text(), R"("handle_right": [5, 2])", R"("handle_right": [5])")) ==
        "bad.json:0: fcurves[0].keyframes[1].handle_right: expected [frame, value] (2 numbers), "
        "got 1 elements");
  CHECK(
      parse_error_message(replaced(clip_text(), R"("array_index": 0)", R"("array_index": 0.5)")) ==
      "bad.json:0: fcurves[0].array_index: expected an integer, got 0.5");
  CHECK(parse_error_message(
            replaced(clip_text(), R"("interpolation": "BEZIER")", R"("interpolation": "SINE")")) ==
        "bad.json:0: fcurves[0].keyframes[1].interpolation: unknown interpolation \"SINE\" "
        "(known: CONSTANT, LINEAR, BEZIER)");
  CHECK(parse_error_message(replaced(clip_text(), R"("extrapolation": "CONSTANT")",
                                     R"("extrapolation": "CYCLIC")")) ==
        "bad.json:0: fcurves[0].extrapolation: unknown extrapolation \"CYCLIC\" "
        "(known: CONSTANT, LINEAR)");
  CHECK(parse_error_message(replaced(clip_text(), R"("handle_left_type": "FREE")",
                                     R"("handle_left_type": "LOOSE")")) ==
        "bad.json:0: fcurves[0].keyframes[1].handle_left_type: unknown handle type \"LOOSE\" "
        "(known: FREE, ALIGNED, VECTOR, AUTO, AUTO_CLAMPED)");
  CHECK(parse_error_message(replaced(clip_text(), R"("frame": 4)", R"("frame": 0)")) ==
        "bad.json:0: fcurves[0].keyframes[1].frame: keyframes out of order: frame 0 does not "
        "come after frame 0");
  CHECK(parse_error_message(replaced(clip_text(), R"("frame": 4)", R"("frame": -2.5)")) ==
        "bad.json:0: fcurves[0].keyframes[1].frame: keyframes out of order: frame -2.5 does not "
        "come after frame 0");
  CHECK(parse_error_message(
            replaced(clip_text(), R"("frame_range": [0, 10])", R"("frame_range": [10, 0])")) ==
        "bad.json:0: frame_range: end 0 is before start 10");
  CHECK(parse_error_message(replaced(clip_text(), R"("fps": 24.0)", R"("fps": 0)")) ==
        "bad.json:0: fps: expected a positive number, got 0");
  CHECK(parse_error_message("[1, 2]") == "bad.json:0: (root): expected an object, got array");
  CHECK(parse_error_message(clip_text(kKey1, "", R"("key_frames_union": [0.0, 4.0, 7.0], )")) ==
        "bad.json:0: key_frames_union: frame 7 is listed but no key is on it");
  CHECK(parse_error_message(clip_text(kKey1, "", R"("key_frames_union": [0.0], )")) ==
        "bad.json:0: key_frames_union: frame 4 carries a key but is not listed");
  CHECK_NOTHROW(parse_curves(
      clip_text(kKey1, R"("group": "Hips", )", R"("key_frames_union": [0.0, 4.0], )"), "ok.json"));
  CHECK(parse_error_message(clip_text(kKey1, R"("group": 3, )")) ==
        "bad.json:0: fcurves[0].group: expected a string, got number");
  CHECK(parse_error_message(replaced(clip_text(), "[" + kKey0 + ", " + kKey1 + "]", "[]")) ==
        "bad.json:0: fcurves[0].keyframes: expected at least one keyframe");
}

TEST_CASE("NaN, Infinity and syntax errors are reported with line and JSON path", "[curves]") {
  // NaN and Infinity are not JSON: the parser stops, and the error gives the value's path.
  CHECK(parse_error_message(replaced(clip_text(), R"("value": 2.0)", R"("value": NaN)")) ==
        "bad.json:1: fcurves[0].keyframes[1].value: expected a finite number, got NaN (NaN and "
        "Infinity are not valid JSON)");
  CHECK(parse_error_message(replaced(clip_text(), R"("handle_left": [3, 2])",
                                     R"("handle_left": [3, -Infinity])")) ==
        "bad.json:1: fcurves[0].keyframes[1].handle_left[1]: expected a finite number, got "
        "-Infinity (NaN and Infinity are not valid JSON)");
  CHECK(parse_error_message(replaced(clip_text(), R"("value": 2.0)", R"("value": 1e999)")) ==
        "bad.json:1: fcurves[0].keyframes[1].value: expected a finite number, got 1e999 "
        "(overflow)");
  // The line is counted from the byte where parsing stopped.
  CHECK(parse_error_message("{\"action\": \"A\",\n \"fps\":\n  NaN}") ==
        "bad.json:3: fps: expected a finite number, got NaN (NaN and Infinity are not valid JSON)");
  const std::string text = clip_text();
  const size_t cut = text.find("pose.bones") + 4;
  CHECK_THAT(parse_error_message(text.substr(0, cut)),
             Catch::StartsWith("bad.json:1: fcurves[0].data_path: invalid JSON at byte " +
                               std::to_string(cut + 1) + ": syntax error") &&
                 Catch::Contains("missing closing quote"));
  CHECK_THAT(parse_error_message(replaced(text, R"("fps": 24.0, )", R"("fps": 24.0 )")),
             Catch::StartsWith("bad.json:1: (root): invalid JSON at byte"));
  CHECK_THROWS_AS(read_curves("/nonexistent/x.keys.json"), aislib::core::IoError);
}

TEST_CASE("ais inspect lists the good files of a folder and each failure, then exits 3",
          "[curves]") {
  const auto dir = aislib::testing::temp_dir("aislib_test_curves", "inspect");
  // Two good actions that animate the armature object, and one malformed file: Python's json
  // writes NaN, which is not JSON.
  write_curves(aislib::testing::object_action("Good_A", 30, 0.1, true), dir + "/a.keys.json");
  write_curves(aislib::testing::object_action("Good_B", 26, 0.7, false), dir + "/c.keys.json");
  std::string text = format_curves(aislib::testing::object_action("Broken", 30, 0.4, true));
  const size_t at = text.find("\"value\": ", text.find("pose.bones[\\\"Spine\\\"]")) + 9;
  const size_t end = text.find_first_of(",\n", at);
  text.replace(at, end - at, "NaN");
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  REQUIRE(line > 1);
  std::ofstream(dir + "/b.keys.json") << text;

  std::string output;
  const int rc = aislib::testing::run_ais_captured({"--log-level", "off", "inspect", dir}, output);
  INFO(output);
  CHECK(rc == 3);  // the parse class
  CHECK_THAT(output, Catch::Contains("Good_A") && Catch::Contains("Good_B") &&
                         Catch::Contains("total: 2 clips, 56 frames"));
  CHECK_THAT(output, Catch::Contains("failed: " + dir + "/b.keys.json:" + std::to_string(line) +
                                     ": fcurves[") &&
                         Catch::Contains("expected a finite number, got NaN"));
  CHECK(output.find("Broken") == std::string::npos);
  // The good files on their own pass.
  fs::remove(dir + "/b.keys.json");
  CHECK(aislib::testing::run_ais_captured({"--log-level", "off", "inspect", dir}, output) == 0);
  fs::remove_all(dir);
}

#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/io/bvh.h"
#include "support_files.h"

using namespace aislib;
using aislib::testing::data_dir;
using aislib::testing::ScopedLogLevel;
using aislib::testing::StderrCapture;
using io::BvhChannel;
using io::BvhClip;
using io::FrameCountPolicy;
namespace fs = std::filesystem;

namespace {

// Line numbers are referred to by the malformed-input tests below.
const std::string kSmall =
    "HIERARCHY\n"                                                                 // 1
    "ROOT Hips\n"                                                                 // 2
    "{\n"                                                                         // 3
    "\tOFFSET 1 2 3\n"                                                            // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"  // 5
    "\tJOINT Spine\n"                                                             // 6
    "\t{\n"                                                                       // 7
    "\t\tOFFSET 0 10 0\n"                                                         // 8
    "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"                              // 9
    "\t\tEnd Site\n"                                                              // 10
    "\t\t{\n"                                                                     // 11
    "\t\t\tOFFSET 0 5 0\n"                                                        // 12
    "\t\t}\n"                                                                     // 13
    "\t}\n"                                                                       // 14
    "}\n"                                                                         // 15
    "MOTION\n"                                                                    // 16
    "Frames: 2\n"                                                                 // 17
    "Frame Time: 0.0333333\n"                                                     // 18
    "0 1 2 3 4 5 6 7 8\n"                                                         // 19
    "9 10 11 12 13 14 15 16 17\n";                                                // 20

/// kSmall with one exact substring replaced; fails the test if `from` is not there.
std::string edit(const std::string& text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  std::string out = text;
  out.replace(at, from.size(), to);
  return out;
}

/// The first `lines` lines of a text (each with its newline).
std::string head_lines(const std::string& text, int lines) {
  size_t at = 0;
  for (int i = 0; i < lines; ++i) at = text.find('\n', at) + 1;
  return text.substr(0, at);
}

std::string to_crlf(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '\n') out.push_back('\r');
    out.push_back(c);
  }
  return out;
}

std::vector<std::string> all_bvh_files() {
  std::vector<std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(data_dir())) {
    if (entry.is_regular_file() && entry.path().extension() == ".bvh") {
      files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

/// Independent reference for the MOTION values: every number after the "Frame Time" line,
/// read with iostreams (slow, simple, shares no code with the reader).
std::vector<double> naive_motion_values(const std::string& text) {
  const size_t at = text.find("Frame Time");
  REQUIRE(at != std::string::npos);
  std::istringstream in(text.substr(text.find('\n', at) + 1));
  std::vector<double> values;
  std::string tok;
  while (in >> tok) values.push_back(std::strtod(tok.c_str(), nullptr));
  return values;
}

void check_same_clip(const BvhClip& a, const BvhClip& b, double tolerance) {
  REQUIRE(a.joints.size() == b.joints.size());
  for (size_t j = 0; j < a.joints.size(); ++j) {
    INFO("joint " << j);
    CHECK(a.joints[j].name == b.joints[j].name);
    CHECK(a.joints[j].parent == b.joints[j].parent);
    CHECK(a.joints[j].channels == b.joints[j].channels);
    CHECK(a.joints[j].has_end_site == b.joints[j].has_end_site);
    for (int k = 0; k < 3; ++k) {
      CHECK(std::abs(a.joints[j].offset[k] - b.joints[j].offset[k]) <= tolerance);
      CHECK(std::abs(a.joints[j].end_site[k] - b.joints[j].end_site[k]) <= tolerance);
    }
  }
  CHECK(a.num_frames == b.num_frames);
  CHECK(a.frame_time == b.frame_time);
  REQUIRE(a.motion.size() == b.motion.size());
  double worst = 0;
  for (size_t i = 0; i < a.motion.size(); ++i) {
    worst = std::max(worst, std::abs(a.motion[i] - b.motion[i]));
  }
  CHECK(worst <= tolerance);
}

}  // namespace

TEST_CASE("BVH small clip parses with joints, channels, end sites and motion", "[bvh]") {
  const BvhClip clip = io::parse_bvh(kSmall, "dir/small.bvh");
  CHECK(clip.name == "small");
  REQUIRE(clip.joints.size() == 2);
  CHECK(clip.joints[0].name == "Hips");
  CHECK(clip.joints[0].parent == -1);
  CHECK(clip.joints[0].offset == std::array<double, 3>{1, 2, 3});
  CHECK(clip.joints[0].channels ==
        std::vector<BvhChannel>{BvhChannel::kXposition, BvhChannel::kYposition,
                                BvhChannel::kZposition, BvhChannel::kZrotation,
                                BvhChannel::kYrotation, BvhChannel::kXrotation});
  CHECK_FALSE(clip.joints[0].has_end_site);
  CHECK(clip.joints[1].name == "Spine");
  CHECK(clip.joints[1].parent == 0);
  CHECK(clip.joints[1].channels == std::vector<BvhChannel>{BvhChannel::kZrotation,
                                                           BvhChannel::kXrotation,
                                                           BvhChannel::kYrotation});
  CHECK(clip.joints[1].has_end_site);
  CHECK(clip.joints[1].end_site == std::array<double, 3>{0, 5, 0});
  CHECK(clip.num_frames == 2);
  CHECK(clip.frame_time == 0.0333333);
  CHECK(clip.fps() == Approx(30.00003));
  REQUIRE(clip.motion.size() == 18);
  for (int i = 0; i < 18; ++i) CHECK(clip.motion[i] == i);

  CHECK(clip.num_channels() == 9);
  CHECK(clip.channel_offset(0) == 0);
  CHECK(clip.channel_offset(1) == 6);
  CHECK_THROWS_AS(clip.channel_offset(2), std::out_of_range);
  CHECK(clip.find_joint("Spine") == 1);
  CHECK(clip.find_joint("Hips") == 0);
  CHECK(clip.find_joint("Head") == -1);
  CHECK(std::string(io::to_string(BvhChannel::kXposition)) == "Xposition");
  CHECK(std::string(io::to_string(BvhChannel::kYposition)) == "Yposition");
  CHECK(std::string(io::to_string(BvhChannel::kZposition)) == "Zposition");
  CHECK(std::string(io::to_string(BvhChannel::kXrotation)) == "Xrotation");
  CHECK(std::string(io::to_string(BvhChannel::kYrotation)) == "Yrotation");
  CHECK(std::string(io::to_string(BvhChannel::kZrotation)) == "Zrotation");
}

TEST_CASE("BVH writer emits standard text with tabs, LF and trimmed fixed precision", "[bvh]") {
  // kSmall is written in exactly the writer's style, so formatting it must reproduce it.
  const BvhClip clip = io::parse_bvh(kSmall, "small.bvh");
  CHECK(io::format_bvh(clip) == kSmall);

  BvhClip c = clip;
  c.motion = {1.23456789, -0.0000001, 1e-7, 123456.5, -2.5, 0.1, 1e6, -1234.0000004,
              0.0000016,  3,          3,    3,        3,    3,   3,   3,
              3,          3};
  c.frame_time = 1.0 / 120.0;
  const std::string text = io::format_bvh(c);
  CHECK_THAT(text, Catch::Contains("Frame Time: 0.008333333333333333\n"));
  CHECK_THAT(text, Catch::Contains("\n1.234568 0 0 123456.5 -2.5 0.1 1000000 -1234 0.000002\n"));
  const BvhClip back = io::parse_bvh(text, "c.bvh");
  CHECK(back.frame_time == c.frame_time);
  check_same_clip(c, back, 1e-6);
}

TEST_CASE("BVH writer refuses clips it cannot write faithfully", "[bvh]") {
  const BvhClip clip = io::parse_bvh(kSmall, "small.bvh");
  BvhClip bad = clip;
  bad.motion.pop_back();
  CHECK_THROWS_WITH(
      io::format_bvh(bad),
      Catch::Contains("motion holds 17 values but num_frames x num_channels = 2 x 9"));
  bad = clip;
  bad.motion[4] = std::nan("");
  CHECK_THROWS_WITH(io::format_bvh(bad), Catch::Contains("non-finite value at frame 0, channel 4"));
  bad = clip;
  bad.joints.push_back(bad.joints[1]);
  bad.joints.back().name = "Orphan";
  bad.joints.back().parent = 5;
  bad.joints.back().channels.clear();
  CHECK_THROWS_WITH(io::format_bvh(bad),
                    Catch::Contains("not in depth-first order: joint 'Orphan'"));
  CHECK_THROWS_AS(io::format_bvh(bad), core::DataError);
}

TEST_CASE("BVH CRLF and LF parse identically, also in error line numbers", "[bvh]") {
  const BvhClip lf = io::parse_bvh(kSmall, "a.bvh");
  const BvhClip crlf = io::parse_bvh(to_crlf(kSmall), "a.bvh");
  check_same_clip(lf, crlf, 0.0);
  const std::string bad = edit(kSmall, "9 10 11", "9 10 x11");
  CHECK_THROWS_WITH(io::parse_bvh(to_crlf(bad), "a.bvh"),
                    Catch::Contains("a.bvh:20: frame 1: expected a number, got 'x11'"));
  // No newline at the end of the text.
  const BvhClip no_final = io::parse_bvh(kSmall.substr(0, kSmall.size() - 1), "a.bvh");
  check_same_clip(lf, no_final, 0.0);
}

TEST_CASE("BVH layout: scientific notation, signs, tabs, runs of spaces, brace on name line",
          "[bvh]") {
  std::string text = edit(kSmall, "0 1 2 3 4 5 6 7 8\n",
                          "  1.5e+01\t\t-2E-3   +3 .5 -.25 1e-400 7.0E2 \t 0.0 -0 \t\n\n");
  text = edit(text, "\tOFFSET 1 2 3", " \t OFFSET   1e0\t2.   +3.0e-0  ");
  text = edit(text, "Frames: 2", "Frames :\t  2  ");
  text = edit(text, "Frame Time: 0.0333333", "Frame \t Time: 3.3e-2");
  text = "\xEF\xBB\xBF" + text;  // UTF-8 byte order mark
  text = edit(text, "\tJOINT Spine\n\t{\n", "\tJOINT   Spine {\n");
  const BvhClip clip = io::parse_bvh(text, "s.bvh");
  CHECK(clip.joints[1].name == "Spine");
  REQUIRE(clip.num_frames == 2);
  const std::vector<double> expected{15, -0.002, 3, 0.5, -0.25, 0, 700, 0, 0};
  for (int i = 0; i < 9; ++i) CHECK(clip.motion[i] == expected[i]);
  CHECK(clip.motion[9] == 9);
  CHECK(clip.joints[0].offset == std::array<double, 3>{1, 2, 3});
  CHECK(clip.frame_time == 0.033);
}

TEST_CASE("BVH joints with 0 channels, a missing CHANNELS line and several roots parse", "[bvh]") {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
      " JOINT B\n {\n  OFFSET 1 0 0\n  CHANNELS 0\n  JOINT C\n  {\n   OFFSET 0 1 0\n"
      "   End Site\n   {\n    OFFSET 0 0 1\n   }\n  }\n }\n}\n"
      "ROOT Prop Box\n{\n OFFSET 5 5 5\n CHANNELS 1 Yrotation\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3 4\n";
  const BvhClip clip = io::parse_bvh(text, "m.bvh");
  REQUIRE(clip.joints.size() == 4);
  CHECK(clip.joints[1].channels.empty());
  CHECK(clip.joints[2].channels.empty());
  CHECK(clip.joints[2].parent == 1);
  CHECK(clip.joints[2].has_end_site);
  CHECK(clip.joints[3].name == "Prop Box");
  CHECK(clip.joints[3].parent == -1);
  CHECK(clip.num_channels() == 4);
  CHECK(clip.channel_offset(3) == 3);
  CHECK(clip.fps() == 2.0);
  const BvhClip back = io::parse_bvh(io::format_bvh(clip), "m.bvh");
  check_same_clip(clip, back, 0.0);
}

TEST_CASE("BVH malformed input: each error names file, line and what was expected", "[bvh]") {
  auto fails_with = [](const std::string& text, const std::string& message,
                       io::BvhReadOptions options = {}) {
    INFO(text);
    CHECK_THROWS_AS(io::parse_bvh(text, "x.bvh", options), core::ParseError);
    CHECK_THROWS_WITH(io::parse_bvh(text, "x.bvh", options), Catch::Contains(message));
  };

  SECTION("the error carries file and line") {
    try {
      io::parse_bvh(edit(kSmall, "0 1 2", "0 x 2"), "dir/x.bvh");
      FAIL("no ParseError");
    } catch (const core::ParseError& e) {
      CHECK(e.file() == "dir/x.bvh");
      CHECK(e.line() == 19);
      CHECK(e.error_class() == core::ErrorClass::kParse);
    }
  }
  SECTION("truncated inside HIERARCHY") {
    fails_with(head_lines(kSmall, 8),
               "x.bvh:8: unexpected end of file in HIERARCHY: expected 'JOINT', 'End Site' or '}' "
               "in joint 'Spine' (opened on line 6)");
    fails_with(head_lines(kSmall, 7) + "\t\tOFFSET 0 10",
               "x.bvh:8: unexpected end of file in HIERARCHY: expected 3 OFFSET values for joint "
               "'Spine', got 2");
    fails_with(head_lines(kSmall, 11), "x.bvh:11: unexpected end of file in HIERARCHY");
    fails_with("", "x.bvh:1: unexpected end of file: expected 'HIERARCHY'");
  }
  SECTION("truncated in the MOTION header") {
    fails_with(head_lines(kSmall, 17),
               "x.bvh:17: unexpected end of file in MOTION header: expected 'Frame Time:'");
    fails_with(head_lines(kSmall, 16),
               "x.bvh:16: unexpected end of file in MOTION header: expected 'Frames:'");
    fails_with(head_lines(kSmall, 17) + "Frame Time:",
               "x.bvh:18: unexpected end of file in MOTION header: expected a frame time");
  }
  SECTION("missing MOTION section") {
    fails_with(head_lines(kSmall, 15), "x.bvh:15: missing MOTION section");
    fails_with(edit(kSmall, "MOTION", "MOTIONS"),
               "x.bvh:16: expected 'ROOT' or 'MOTION', got 'MOTIONS'");
  }
  SECTION("wrong number of values on a frame line") {
    fails_with(edit(kSmall, "9 10 11 12 13 14 15 16 17", "9 10 11 12 13 14 15 16"),
               "x.bvh:20: frame 1: expected 9 values, got 8");
    fails_with(edit(kSmall, "0 1 2 3 4 5 6 7 8", "0 1 2 3 4 5 6 7 8 9"),
               "x.bvh:19: frame 0: expected 9 values, got 10");
  }
  SECTION("non-numeric and non-finite frame values") {
    fails_with(edit(kSmall, "9 10 11", "9 10 1,1"),
               "x.bvh:20: frame 1: expected a number, got '1,1'");
    fails_with(edit(kSmall, "0 1 2", "0 abc 2"), "x.bvh:19: frame 0: expected a number, got 'abc'");
    fails_with(edit(kSmall, "0 1 2", "0 nan 2"), "x.bvh:19: frame 0: non-finite value 'nan'");
    fails_with(edit(kSmall, "0 1 2", "0 -inf 2"), "x.bvh:19: frame 0: non-finite value '-inf'");
    fails_with(edit(kSmall, "0 1 2", "0 1e999 2"), "x.bvh:19: frame 0: non-finite value '1e999'");
    fails_with(edit(kSmall, "OFFSET 0 10 0", "OFFSET 0 NaN 0"),
               "x.bvh:8: non-finite value 'NaN' in OFFSET of joint 'Spine'");
    fails_with(edit(kSmall, "OFFSET 0 10 0", "OFFSET 0 ten 0"),
               "x.bvh:8: expected a number in OFFSET of joint 'Spine', got 'ten'");
  }
  SECTION("bad CHANNELS count or name") {
    fails_with(edit(kSmall, "CHANNELS 3", "CHANNELS x"),
               "x.bvh:9: expected a channel count from 0 to 6 after CHANNELS in joint 'Spine', "
               "got 'x'");
    fails_with(edit(kSmall, "CHANNELS 3", "CHANNELS 7"),
               "x.bvh:9: expected a channel count from 0 to 6 after CHANNELS in joint 'Spine', "
               "got '7'");
    fails_with(edit(kSmall, "CHANNELS 3 Zrotation Xrotation", "CHANNELS 3 Zrotation Xrot"),
               "x.bvh:9: unknown channel name 'Xrot' in joint 'Spine'");
    fails_with(edit(kSmall, "CHANNELS 3", "CHANNELS 4"),
               "x.bvh:9: CHANNELS of joint 'Spine' declares 4 channels but names 3");
    fails_with(edit(kSmall, "CHANNELS 3", "CHANNELS 2"),
               "x.bvh:9: CHANNELS of joint 'Spine' declares 2 channels but names 3");
    fails_with(edit(kSmall, "Zrotation Xrotation Yrotation\n", "Zrotation Xrotation Zrotation\n"),
               "x.bvh:9: duplicate channel 'Zrotation' in joint 'Spine'");
  }
  SECTION("unbalanced braces") {
    fails_with(edit(kSmall, "}\nMOTION", "}\n}\nMOTION"),
               "x.bvh:16: unbalanced braces: '}' without a matching '{'");
    fails_with(edit(kSmall, "\t}\n}\nMOTION", "\t}\nMOTION"),
               "x.bvh:15: unbalanced braces: MOTION reached while joint 'Hips' (opened on line 2) "
               "is not closed");
    fails_with(edit(kSmall, "\t\t\tOFFSET 0 5 0\n\t\t}\n", "\t\t\tOFFSET 0 5 0\n\t\tJOINT Tip\n"),
               "x.bvh:13: unbalanced braces: expected '}' to close the End Site of joint 'Spine', "
               "got 'JOINT'");
  }
  SECTION("'Frames:' not a non-negative integer") {
    fails_with(edit(kSmall, "Frames: 2", "Frames: -1"),
               "x.bvh:17: 'Frames:' expects a non-negative integer, got '-1'");
    fails_with(edit(kSmall, "Frames: 2", "Frames: 2.5"),
               "x.bvh:17: 'Frames:' expects a non-negative integer, got '2.5'");
    fails_with(edit(kSmall, "Frames: 2", "Frames: many"),
               "x.bvh:17: 'Frames:' expects a non-negative integer, got 'many'");
    fails_with(edit(kSmall, "Frames: 2", "Frames: 99999999999999999999999"),
               "x.bvh:17: 'Frames:' expects a non-negative integer, got '99999999999999999999999'");
    fails_with(edit(kSmall, "Frame Time: 0.0333333", "Frame Time: 0"),
               "x.bvh:18: 'Frame Time:' expects a positive number of seconds, got '0'");
  }
  SECTION("structure keywords") {
    fails_with(edit(kSmall, "HIERARCHY", "HIERARCH"),
               "x.bvh:1: expected 'HIERARCHY', got 'HIERARCH'");
    fails_with(edit(kSmall, "\tJOINT Spine", "\tJOINT"),
               "x.bvh:6: expected a joint name after JOINT");
    fails_with(
        edit(kSmall, "Zrotation Xrotation Yrotation\n", "Zrotation Xrotation Yrotation\nROOT B\n"),
        "x.bvh:10: unbalanced braces: 'ROOT' inside joint 'Spine' (opened on line 6)");
    fails_with(edit(kSmall, "End Site", "End Point"),
               "x.bvh:10: expected 'Site' after 'End', got 'Point'");
  }
}

TEST_CASE("BVH resource bounds: absurd frame counts and nesting depth", "[bvh]") {
  SECTION("a header claiming 10^12 frames is an error under either policy, before any work") {
    const std::string text = edit(kSmall, "Frames: 2", "Frames: 1000000000000");
    const std::string message =
        "x.bvh:17: 'Frames:' declares 1000000000000 frames; at most 10000000 are supported";
    CHECK_THROWS_WITH(io::parse_bvh(text, "x.bvh"), message);
    io::BvhReadOptions strict;
    strict.frame_count_policy = FrameCountPolicy::kStrict;
    CHECK_THROWS_WITH(io::parse_bvh(text, "x.bvh", strict), message);
    // Within the bound, a header larger than the text reserves only what the text can hold.
    const std::string many = edit(kSmall, "Frames: 2", "Frames: 10000000");
    ScopedLogLevel quiet(core::LogLevel::kError);
    const BvhClip clip = io::parse_bvh(many, "x.bvh");
    CHECK(clip.num_frames == 2);
    CHECK(clip.motion.capacity() < 100);
  }
  SECTION("nesting deeper than kMaxBvhDepth is an error, exactly kMaxBvhDepth parses") {
    auto nested = [](int depth) {
      // Lines: 1 HIERARCHY, 2-4 the root, then 3 lines per JOINT: JOINT k at line 5 + 3 (k - 1).
      std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n";
      for (int k = 1; k < depth; ++k) text += "JOINT j" + std::to_string(k) + "\n{\nOFFSET 0 1 0\n";
      for (int k = 0; k < depth; ++k) text += "}\n";
      return text + "MOTION\nFrames: 0\nFrame Time: 0.1\n";
    };
    const BvhClip deepest = io::parse_bvh(nested(io::kMaxBvhDepth), "d.bvh");
    CHECK(deepest.joints.size() == static_cast<size_t>(io::kMaxBvhDepth));
    CHECK(deepest.joints.back().parent == io::kMaxBvhDepth - 2);
    CHECK_THROWS_WITH(io::parse_bvh(nested(io::kMaxBvhDepth + 1), "d.bvh"),
                      Catch::Contains("d.bvh:" + std::to_string(5 + 3 * (io::kMaxBvhDepth - 1)) +
                                      ": hierarchy nested deeper than 1024 levels"));
    CHECK_THROWS_WITH(io::parse_bvh(nested(100000), "d.bvh"),
                      Catch::Contains("hierarchy nested deeper than 1024 levels"));
  }
}

TEST_CASE("BVH frame-count policy on fewer frame lines than declared", "[bvh]") {
  const std::string text = edit(kSmall, "Frames: 2", "Frames: 5");
  std::string log;
  BvhClip clip;
  {
    ScopedLogLevel warn(core::LogLevel::kWarn);
    StderrCapture capture;
    clip = io::parse_bvh(text, "few.bvh");
    log = capture.text();
  }
  CHECK(clip.num_frames == 2);
  CHECK(clip.motion.size() == 18);
  CHECK_THAT(log, Catch::Contains("few.bvh:17: 'Frames:' declares 5 frames but the file holds 2 "
                                  "frame lines"));
  io::BvhReadOptions strict;
  strict.frame_count_policy = FrameCountPolicy::kStrict;
  CHECK_THROWS_WITH(
      io::parse_bvh(text, "few.bvh", strict),
      Catch::Contains("few.bvh:17: 'Frames:' declares 5 frames but the file holds 2"));
  // A matching count logs nothing.
  ScopedLogLevel warn(core::LogLevel::kWarn);
  StderrCapture capture;
  io::parse_bvh(kSmall, "ok.bvh", strict);
  CHECK(capture.text().empty());
}

TEST_CASE("BVH LaFAN1 ground1_subject5: 22 joints, 30 fps, the benchmark parents", "[bvh]") {
  const std::string path = data_dir() + "/lafan1/ground1_subject5.bvh";
  const BvhClip clip = io::read_bvh(path);
  CHECK(clip.name == "ground1_subject5");
  REQUIRE(clip.joints.size() == 22);
  CHECK(clip.frame_time == 0.033333);  // "Frame Time: 0.033333" in the file
  CHECK(clip.fps() == Approx(30.0).epsilon(1e-4));
  CHECK(clip.joints[0].channels ==
        std::vector<BvhChannel>{BvhChannel::kXposition, BvhChannel::kYposition,
                                BvhChannel::kZposition, BvhChannel::kZrotation,
                                BvhChannel::kYrotation, BvhChannel::kXrotation});
  for (size_t j = 1; j < clip.joints.size(); ++j) {
    CHECK(clip.joints[j].channels == std::vector<BvhChannel>{BvhChannel::kZrotation,
                                                             BvhChannel::kYrotation,
                                                             BvhChannel::kXrotation});
  }
  std::vector<int> parents;
  for (const auto& j : clip.joints) parents.push_back(j.parent);
  CHECK(parents == std::vector<int>{-1, 0,  1,  2,  3,  0,  5,  6,  7,  0,  9,
                                    10, 11, 12, 11, 14, 15, 16, 11, 18, 19, 20});
  CHECK(clip.num_channels() == 6 + 21 * 3);
  // From the file's text: ROOT Hips with OFFSET -194.063202 92.047737 269.678192.
  CHECK(clip.joints[0].name == "Hips");
  CHECK(clip.joints[0].offset == std::array<double, 3>{-194.063202, 92.047737, 269.678192});
  CHECK(clip.joints[1].name == "LeftUpLeg");
  // Every motion value against an independent iostream reading of the same text.
  const std::vector<double> reference = naive_motion_values(core::read_text_file(path));
  REQUIRE(reference.size() == clip.motion.size());
  CHECK(reference == clip.motion);
}

TEST_CASE("BVH Boxing_Toes declares 3069 frames but holds 3070", "[bvh]") {
  const std::string path = data_dir() + "/cmu_assimp/Boxing_Toes.bvh";
  std::string log;
  BvhClip clip;
  {
    ScopedLogLevel warn(core::LogLevel::kWarn);
    StderrCapture capture;
    clip = io::read_bvh(path);
    log = capture.text();
  }
  CHECK(clip.num_frames == 3070);
  CHECK(clip.motion.size() == 3070u * clip.num_channels());
  CHECK(clip.frame_time == 0.01);
  CHECK_THAT(log, Catch::Contains("Boxing_Toes.bvh:128: 'Frames:' declares 3069 frames but the "
                                  "file holds 3070 frame lines"));
  CHECK(naive_motion_values(core::read_text_file(path)) == clip.motion);

  io::BvhReadOptions strict;
  strict.frame_count_policy = FrameCountPolicy::kStrict;
  CHECK_THROWS_AS(io::read_bvh(path, strict), core::ParseError);
  CHECK_THROWS_WITH(io::read_bvh(path, strict),
                    Catch::Contains("Boxing_Toes.bvh:128: 'Frames:' declares 3069 frames"));
}

TEST_CASE("BVH read -> write -> read round trip for every .bvh under the data folder", "[bvh]") {
  const std::vector<std::string> files = all_bvh_files();
  // lafan1 27 + bandai_namco 174 + quaternius 24 + cmu_assimp 3 (shared/data/README.md).
  REQUIRE(files.size() >= 228);
  ScopedLogLevel quiet(core::LogLevel::kError);  // Boxing_Toes' frame-count warning is tested above
  const auto start = std::chrono::steady_clock::now();
  size_t frames = 0;
  for (const std::string& path : files) {
    INFO(path);
    const BvhClip clip = io::read_bvh(path);
    REQUIRE(clip.num_frames > 0);
    REQUIRE(clip.motion.size() ==
            static_cast<size_t>(clip.num_frames) * static_cast<size_t>(clip.num_channels()));
    const std::string text = io::format_bvh(clip);
    REQUIRE(text.find('\r') == std::string::npos);
    const BvhClip back = io::parse_bvh(text, path, {FrameCountPolicy::kStrict});
    check_same_clip(clip, back, 1e-4);
    frames += static_cast<size_t>(clip.num_frames);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  WARN("round trip of " << files.size() << " BVH files (" << frames << " frames) took " << seconds
                        << " s");
  // Bandai-Namco and Quaternius carry scientific notation and 6-channel joints: spot-check them
  // against the independent reading too.
  for (const char* rel : {"/bandai_namco/dataset-1_bye_feminine_001.bvh",
                          "/quaternius/Male_Casual/Man_Idle.bvh", "/cmu_assimp/01_01.bvh"}) {
    const std::string path = data_dir() + rel;
    INFO(path);
    CHECK(naive_motion_values(core::read_text_file(path)) == io::read_bvh(path).motion);
  }
}

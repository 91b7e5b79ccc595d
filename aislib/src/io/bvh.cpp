#include "aislib/io/bvh.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <system_error>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"

namespace aislib::io {
namespace {

using core::ParseError;

// Resource bounds (docs/security.md): a header or hierarchy past them is a ParseError before any
// work. 10^7 frames is about 92 hours at 30 fps.
constexpr long long kMaxBvhFrames = 10'000'000;
constexpr int kMaxBvhJoints = 10'000;

inline bool is_blank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}
inline bool is_space(char c) { return is_blank(c) || c == '\n'; }

/// Quotes a token for an error message, cut short so that a binary blob cannot flood the log.
std::string quote(std::string_view token) {
  constexpr size_t kMax = 40;
  if (token.size() <= kMax) return "'" + std::string(token) + "'";
  return "'" + std::string(token.substr(0, kMax)) + "...'";
}

enum class NumberStatus { kOk, kNotNumber, kNonFinite };

/// Parses a whole token as a double. from_chars rejects a leading '+', which BVH writers emit.
NumberStatus parse_number(std::string_view token, double* value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return NumberStatus::kNotNumber;
  auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ptr != last) return NumberStatus::kNotNumber;
  if (ec == std::errc::result_out_of_range) {
    // from_chars reports both overflow and underflow; strtod tells them apart (rare path).
    const std::string copy(first, last);
    *value = std::strtod(copy.c_str(), nullptr);
    return std::isfinite(*value) ? NumberStatus::kOk : NumberStatus::kNonFinite;
  }
  if (ec != std::errc()) return NumberStatus::kNotNumber;
  return std::isfinite(*value) ? NumberStatus::kOk : NumberStatus::kNonFinite;
}

bool parse_channel(std::string_view name, BvhChannel* channel) {
  static constexpr BvhChannel kAll[] = {BvhChannel::kXposition, BvhChannel::kYposition,
                                        BvhChannel::kZposition, BvhChannel::kXrotation,
                                        BvhChannel::kYrotation, BvhChannel::kZrotation};
  for (BvhChannel c : kAll) {
    if (name == to_string(c)) {
      *channel = c;
      return true;
    }
  }
  return false;
}

/// A cursor over the whole text that tracks the 1-based line. Tokens are whitespace-separated.
class Cursor {
 public:
  Cursor(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {
    ends_with_newline_ = !text.empty() && text.back() == '\n';
    // A UTF-8 byte order mark is not part of the first keyword.
    if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") p_ += 3;
  }

  struct Mark {
    const char* p;
    int line;
  };
  Mark mark() const { return {p_, line_}; }
  void restore(Mark m) {
    p_ = m.p;
    line_ = m.line;
  }

  int line() const { return line_; }
  size_t remaining() const { return static_cast<size_t>(end_ - p_); }

  /// The line an end-of-file error points at: the last line that exists in the text.
  int eof_line() const { return std::max(1, ends_with_newline_ ? line_ - 1 : line_); }

  /// Skips whitespace including newlines; true if a token follows.
  bool skip_space() {
    while (p_ != end_ && is_space(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    return p_ != end_;
  }

  /// Skips blanks on this line; true if the line (or the text) ends here.
  bool at_line_end() {
    while (p_ != end_ && is_blank(*p_)) ++p_;
    return p_ == end_ || *p_ == '\n';
  }

  /// Consumes the newline that ends the current line (the caller checked at_line_end()).
  void next_line() {
    if (p_ != end_) {
      ++p_;
      ++line_;
    }
  }

  /// The next token on any line, or an empty view at the end of the text. `*line` gets its line.
  std::string_view token(int* line) {
    skip_space();
    *line = line_;
    return token_here();
  }

  /// The next token on this line, or an empty view if the line ends first.
  std::string_view token_on_line() {
    if (at_line_end()) return {};
    return token_here();
  }

  /// The rest of the current line with surrounding blanks removed (joint names may hold spaces).
  std::string_view rest_of_line() {
    at_line_end();
    const char* start = p_;
    while (p_ != end_ && *p_ != '\n') ++p_;
    const char* stop = p_;
    while (stop != start && is_blank(stop[-1])) --stop;
    return {start, static_cast<size_t>(stop - start)};
  }

 private:
  std::string_view token_here() {
    const char* start = p_;
    while (p_ != end_ && !is_space(*p_)) ++p_;
    return {start, static_cast<size_t>(p_ - start)};
  }

  const char* p_;
  const char* end_;
  int line_ = 1;
  bool ends_with_newline_ = false;
};

class Parser {
 public:
  Parser(std::string_view text, const std::string& source, const BvhReadOptions& options)
      : cur_(text), source_(source), options_(options) {}

  BvhClip parse() {
    clip_.name = std::filesystem::path(source_).stem().string();
    parse_hierarchy();
    parse_motion();
    return std::move(clip_);
  }

 private:
  [[noreturn]] void fail(int line, const std::string& what) const {
    throw ParseError(source_, line, what);
  }

  /// Next token; at the end of the text fails with "unexpected end of file in <section>".
  std::string_view require_token(const char* section, const std::string& expected, int* line) {
    std::string_view tok = cur_.token(line);
    if (tok.empty()) {
      fail(cur_.eof_line(),
           std::string("unexpected end of file in ") + section + ": expected " + expected);
    }
    return tok;
  }

  std::string joint_label(int joint) const { return "joint '" + clip_.joints[joint].name + "'"; }

  void read_offset(const std::string& owner, std::array<double, 3>* offset) {
    for (int k = 0; k < 3; ++k) {
      int line = 0;
      std::string_view tok = require_token(
          "HIERARCHY", "3 OFFSET values for " + owner + ", got " + std::to_string(k), &line);
      switch (parse_number(tok, &(*offset)[k])) {
        case NumberStatus::kOk:
          break;
        case NumberStatus::kNotNumber:
          fail(line, "expected a number in OFFSET of " + owner + ", got " + quote(tok));
        case NumberStatus::kNonFinite:
          fail(line, "non-finite value " + quote(tok) + " in OFFSET of " + owner);
      }
    }
  }

  void read_channels(int joint) {
    const std::string owner = joint_label(joint);
    const int line = cur_.line();
    std::string_view count_tok = cur_.token_on_line();
    int count = -1;
    if (!count_tok.empty()) {
      auto [ptr, ec] =
          std::from_chars(count_tok.data(), count_tok.data() + count_tok.size(), count);
      if (ec != std::errc() || ptr != count_tok.data() + count_tok.size()) count = -1;
    }
    if (count < 0 || count > 6) {
      fail(line, "expected a channel count from 0 to 6 after CHANNELS in " + owner + ", got " +
                     (count_tok.empty() ? std::string("end of line") : quote(count_tok)));
    }
    std::vector<BvhChannel>& channels = clip_.joints[joint].channels;
    for (int k = 0; k < count; ++k) {
      std::string_view name = cur_.token_on_line();
      if (name.empty()) {
        fail(line, "CHANNELS of " + owner + " declares " + std::to_string(count) +
                       " channels but names " + std::to_string(k));
      }
      BvhChannel channel;
      if (!parse_channel(name, &channel)) {
        fail(line, "unknown channel name " + quote(name) + " in " + owner +
                       " (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or "
                       "Zrotation)");
      }
      if (std::find(channels.begin(), channels.end(), channel) != channels.end()) {
        fail(line, "duplicate channel " + quote(name) + " in " + owner);
      }
      channels.push_back(channel);
    }
    if (!cur_.at_line_end()) {
      int extra = 0;
      while (!cur_.token_on_line().empty()) ++extra;
      fail(line, "CHANNELS of " + owner + " declares " + std::to_string(count) +
                     " channels but names " + std::to_string(count + extra));
    }
  }

  // Iterative, with an explicit stack of open joints, so deep nesting cannot overflow the C++
  // stack.
  void parse_hierarchy() {
    int line = 0;
    std::string_view tok = cur_.token(&line);
    if (tok.empty()) fail(cur_.eof_line(), "unexpected end of file: expected 'HIERARCHY'");
    if (tok != "HIERARCHY") fail(line, "expected 'HIERARCHY', got " + quote(tok));

    struct Open {
      int joint;
      int line;
    };
    std::vector<Open> stack;
    for (;;) {
      if (stack.empty()) {
        // Between top-level joints: another ROOT (several roots are kept) or MOTION.
        tok = cur_.token(&line);
        if (tok.empty()) {
          if (clip_.joints.empty()) {
            fail(cur_.eof_line(), "unexpected end of file in HIERARCHY: expected 'ROOT'");
          }
          fail(cur_.eof_line(), "missing MOTION section: end of file after HIERARCHY");
        }
        if (tok == "MOTION") {
          if (clip_.joints.empty()) fail(line, "expected 'ROOT' before MOTION");
          return;
        }
        if (tok == "}") fail(line, "unbalanced braces: '}' without a matching '{'");
        if (tok != "ROOT") {
          fail(line, std::string(clip_.joints.empty() ? "expected 'ROOT'"
                                                      : "expected 'ROOT' or 'MOTION'") +
                         ", got " + quote(tok));
        }
        stack.push_back({open_joint(-1, line), line});
        continue;
      }

      const int joint = stack.back().joint;
      tok = require_token("HIERARCHY",
                          "'JOINT', 'End Site' or '}' in " + joint_label(joint) +
                              " (opened on line " + std::to_string(stack.back().line) + ")",
                          &line);
      if (tok == "}") {
        stack.pop_back();
      } else if (tok == "JOINT") {
        if (stack.size() >= static_cast<size_t>(kMaxBvhDepth)) {
          fail(line, "hierarchy nested deeper than " + std::to_string(kMaxBvhDepth) + " levels");
        }
        stack.push_back({open_joint(joint, line), line});
      } else if (tok == "End") {
        parse_end_site(joint, line);
      } else if (tok == "ROOT") {
        fail(line, "unbalanced braces: 'ROOT' inside " + joint_label(joint) + " (opened on line " +
                       std::to_string(stack.back().line) + ")");
      } else if (tok == "MOTION") {
        fail(line, "unbalanced braces: MOTION reached while " + joint_label(joint) +
                       " (opened on line " + std::to_string(stack.back().line) + ") is not closed");
      } else if (tok == "OFFSET" || tok == "CHANNELS") {
        fail(line, "unexpected " + std::string(tok) + " in " + joint_label(joint) +
                       ": it must come right after the joint's '{'");
      } else {
        fail(line, "expected 'JOINT', 'End Site' or '}' in " + joint_label(joint) + ", got " +
                       quote(tok));
      }
    }
  }

  /// Reads "<name> { OFFSET x y z [CHANNELS n ...]" after ROOT/JOINT; returns the joint index.
  int open_joint(int parent, int keyword_line) {
    const char* keyword = parent < 0 ? "ROOT" : "JOINT";
    if (clip_.joints.size() >= static_cast<size_t>(kMaxBvhJoints)) {
      fail(keyword_line, "more than " + std::to_string(kMaxBvhJoints) + " joints");
    }
    std::string_view name = cur_.rest_of_line();
    // Some writers put the brace on the name's line: "JOINT Spine {".
    const bool brace_on_line = !name.empty() && name.back() == '{';
    if (brace_on_line) {
      name.remove_suffix(1);
      while (!name.empty() && is_blank(name.back())) name.remove_suffix(1);
    }
    if (name.empty()) fail(keyword_line, std::string("expected a joint name after ") + keyword);
    BvhJoint joint;
    joint.name = std::string(name);
    joint.parent = parent;
    clip_.joints.push_back(std::move(joint));
    const int index = static_cast<int>(clip_.joints.size()) - 1;
    const std::string owner = joint_label(index);

    int line = 0;
    std::string_view tok;
    if (!brace_on_line) {
      tok = require_token("HIERARCHY", "'{' after " + owner, &line);
      if (tok != "{") fail(line, "expected '{' after " + owner + ", got " + quote(tok));
    }
    tok = require_token("HIERARCHY", "'OFFSET' in " + owner, &line);
    if (tok != "OFFSET") fail(line, "expected 'OFFSET' in " + owner + ", got " + quote(tok));
    read_offset(owner, &clip_.joints[index].offset);

    // CHANNELS is optional (a joint without it has 0 channels); peek at the next token.
    const Cursor::Mark before = cur_.mark();
    tok = cur_.token(&line);
    if (tok == "CHANNELS") {
      read_channels(index);
    } else {
      cur_.restore(before);  // EOF or a child: the caller's loop reports or reads it.
    }
    return index;
  }

  void parse_end_site(int joint, int end_line) {
    const std::string owner = "the End Site of " + joint_label(joint);
    int line = 0;
    std::string_view tok = require_token("HIERARCHY", "'Site' after 'End'", &line);
    if (tok != "Site") fail(line, "expected 'Site' after 'End', got " + quote(tok));
    if (clip_.joints[joint].has_end_site) {
      fail(end_line, joint_label(joint) + " has more than one End Site");
    }
    tok = require_token("HIERARCHY", "'{' after 'End Site'", &line);
    if (tok != "{") fail(line, "expected '{' after 'End Site', got " + quote(tok));
    tok = require_token("HIERARCHY", "'OFFSET' in " + owner, &line);
    if (tok != "OFFSET") fail(line, "expected 'OFFSET' in " + owner + ", got " + quote(tok));
    read_offset(owner, &clip_.joints[joint].end_site);
    tok = require_token("HIERARCHY", "'}' to close " + owner, &line);
    if (tok != "}")
      fail(line, "unbalanced braces: expected '}' to close " + owner + ", got " + quote(tok));
    clip_.joints[joint].has_end_site = true;
  }

  /// Accepts "Frames:" as one token or as "Frames" ":".
  void expect_label(std::string_view word, const std::string& label) {
    int line = 0;
    std::string_view tok = require_token("MOTION header", quote(label), &line);
    if (tok.size() == word.size() + 1 && tok.substr(0, word.size()) == word && tok.back() == ':') {
      return;
    }
    if (tok == word) {
      tok = require_token("MOTION header", quote(label), &line);
      if (tok == ":") return;
    }
    fail(line, "expected " + quote(label) + ", got " + quote(tok));
  }

  void parse_motion() {
    int line = 0;
    expect_label("Frames", "Frames:");
    std::string_view tok = require_token("MOTION header", "a frame count after 'Frames:'", &line);
    const int frames_line = line;
    long long declared = -1;
    {
      auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), declared);
      if (ec != std::errc() || ptr != tok.data() + tok.size() || declared < 0) {
        fail(line, "'Frames:' expects a non-negative integer, got " + quote(tok));
      }
      if (declared > kMaxBvhFrames) {
        fail(line, "'Frames:' declares " + std::to_string(declared) + " frames; at most " +
                       std::to_string(kMaxBvhFrames) + " are supported");
      }
    }
    int time_line = 0;
    {
      // "Frame Time:" is two tokens; the first may be glued as "Frame" + "Time:" or "Time" ":".
      tok = require_token("MOTION header", "'Frame Time:'", &time_line);
      if (tok != "Frame") fail(time_line, "expected 'Frame Time:', got " + quote(tok));
      expect_label("Time", "Frame Time:");
    }
    tok = require_token("MOTION header", "a frame time after 'Frame Time:'", &line);
    double frame_time = 0;
    const NumberStatus status = parse_number(tok, &frame_time);
    if (status == NumberStatus::kNonFinite)
      fail(line, "non-finite value " + quote(tok) + " as frame time");
    if (status != NumberStatus::kOk || !(frame_time > 0)) {
      fail(line, "'Frame Time:' expects a positive number of seconds, got " + quote(tok));
    }
    clip_.frame_time = frame_time;
    if (!cur_.at_line_end()) {
      fail(line, "unexpected " + quote(cur_.token_on_line()) + " after the frame time");
    }
    cur_.next_line();

    const long long read = parse_frames(declared);
    if (read != declared) {
      const std::string message = "'Frames:' declares " + std::to_string(declared) +
                                  " frames but the file holds " + std::to_string(read) +
                                  " frame lines";
      if (options_.frame_count_policy == FrameCountPolicy::kStrict) fail(frames_line, message);
      core::log_warn("{}:{}: {}; keeping the {} frames present", source_, frames_line, message,
                     read);
    }
    clip_.num_frames = static_cast<int>(read);
  }

  /// Reads every frame line to the end of the text; returns how many were read.
  long long parse_frames(long long declared) {
    const int nc = clip_.num_channels();
    if (nc > 0) {
      // Each value needs at least one character and one separator, so the rest of the text bounds
      // how many frames can follow: a header claiming 10^12 frames allocates nothing extra.
      const size_t max_frames = cur_.remaining() / (2 * static_cast<size_t>(nc)) + 1;
      const size_t expect = std::min(static_cast<size_t>(declared), max_frames);
      clip_.motion.reserve(expect * static_cast<size_t>(nc));
    }

    long long frames = 0;
    std::vector<double> row(static_cast<size_t>(nc));
    while (cur_.skip_space()) {
      // skip_space crossed blank lines; we are at the first token of a frame line.
      const int line = cur_.line();
      int got = 0;
      while (!cur_.at_line_end()) {
        std::string_view tok = cur_.token_on_line();
        if (got < nc) {
          switch (parse_number(tok, &row[got])) {
            case NumberStatus::kOk:
              break;
            case NumberStatus::kNotNumber:
              fail(line,
                   "frame " + std::to_string(frames) + ": expected a number, got " + quote(tok));
            case NumberStatus::kNonFinite:
              fail(line, "frame " + std::to_string(frames) + ": non-finite value " + quote(tok));
          }
        }
        ++got;
      }
      if (got != nc) {
        fail(line, "frame " + std::to_string(frames) + ": expected " + std::to_string(nc) +
                       " values, got " + std::to_string(got));
      }
      clip_.motion.insert(clip_.motion.end(), row.begin(), row.end());
      ++frames;
      if (frames > kMaxBvhFrames) {
        fail(line, "more than " + std::to_string(kMaxBvhFrames) + " frame lines");
      }
    }
    if (nc == 0) {
      // Frame lines without values cannot be told from blank lines: the header is all there is
      // (and it is bounded by kMaxBvhFrames).
      return declared;
    }
    return frames;
  }

  Cursor cur_;
  const std::string& source_;
  const BvhReadOptions& options_;
  BvhClip clip_;
};

/// Fixed 6 decimals like "%.6f" (well inside the 1e-4 round-trip bound), trailing zeros trimmed
/// for size. std::to_chars is correctly rounded and several times faster than fmt's "{:.6f}".
void append_fixed(std::string& out, double value) {
  char buf[400];  // DBL_MAX in fixed notation has 309 integer digits
  const std::to_chars_result r =
      std::to_chars(buf, buf + sizeof(buf), value, std::chars_format::fixed, 6);
  const char* end = r.ptr;
  while (end[-1] == '0') --end;  // fixed with precision 6 always has a '.', so this stops there
  if (end[-1] == '.') --end;
  if (end - buf == 2 && buf[0] == '-' && buf[1] == '0') {
    out.push_back('0');  // "-0.000000" is zero
    return;
  }
  out.append(buf, static_cast<size_t>(end - buf));
}

void append_indent(std::string& out, size_t depth) {
  for (size_t i = 0; i < depth; ++i) out.push_back('\t');
}

void append(std::string& out, std::string_view text) { out.append(text.data(), text.size()); }

void append_offset(std::string& out, size_t depth, const std::array<double, 3>& offset,
                   const std::string& owner) {
  for (double v : offset) {
    if (!std::isfinite(v)) throw core::DataError("BVH write: non-finite OFFSET value in " + owner);
  }
  append_indent(out, depth);
  append(out, "OFFSET");
  for (double v : offset) {
    out.push_back(' ');
    append_fixed(out, v);
  }
  out.push_back('\n');
}

void validate_name(const std::string& name, size_t index) {
  if (name.empty()) throw core::DataError(fmt::format("BVH write: joint {} has no name", index));
  if (name.find_first_of("\r\n") != std::string::npos || is_blank(name.front()) ||
      is_blank(name.back())) {
    throw core::DataError(
        fmt::format("BVH write: joint name '{}' has a line break or surrounding blanks", name));
  }
}

}  // namespace

int BvhClip::num_channels() const {
  int n = 0;
  for (const BvhJoint& j : joints) n += static_cast<int>(j.channels.size());
  return n;
}

int BvhClip::channel_offset(int joint) const {
  if (joint < 0 || joint >= static_cast<int>(joints.size())) {
    throw std::out_of_range(
        fmt::format("channel_offset: joint {} out of range [0, {})", joint, joints.size()));
  }
  int n = 0;
  for (int j = 0; j < joint; ++j) n += static_cast<int>(joints[j].channels.size());
  return n;
}

int BvhClip::find_joint(std::string_view joint_name) const {
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == joint_name) return static_cast<int>(j);
  }
  return -1;
}

const char* to_string(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "unknown";
}

BvhClip parse_bvh(std::string_view text, const std::string& source, const BvhReadOptions& options) {
  return Parser(text, source, options).parse();
}

BvhClip read_bvh(const std::string& path, const BvhReadOptions& options) {
  const std::string text = core::read_text_file(path);
  return parse_bvh(text, path, options);
}

std::string format_bvh(const BvhClip& clip) {
  const size_t nj = clip.joints.size();
  if (nj == 0) throw core::DataError("BVH write: the clip has no joints");
  const int nc = clip.num_channels();
  if (clip.num_frames < 0 ||
      clip.motion.size() != static_cast<size_t>(clip.num_frames) * static_cast<size_t>(nc)) {
    throw core::DataError(
        fmt::format("BVH write: motion holds {} values but num_frames x num_channels = {} x {}",
                    clip.motion.size(), clip.num_frames, nc));
  }
  if (!(clip.frame_time > 0) || !std::isfinite(clip.frame_time)) {
    throw core::DataError(fmt::format("BVH write: frame time {} is not positive", clip.frame_time));
  }

  std::string out;
  // Reserving up front avoids regrowing (and copying) a buffer of ~100 MB for long clips.
  out.reserve(nj * 160 + clip.motion.size() * 11 + 64);
  append(out, "HIERARCHY\n");
  // The file nests joints, so they must be in depth-first order: each parent is still open.
  std::vector<int> open;
  for (size_t j = 0; j < nj; ++j) {
    const BvhJoint& joint = clip.joints[j];
    validate_name(joint.name, j);
    if (joint.channels.size() > 6) {
      throw core::DataError(fmt::format("BVH write: joint '{}' has {} channels (at most 6)",
                                        joint.name, joint.channels.size()));
    }
    while (!open.empty() && open.back() != joint.parent) {
      open.pop_back();
      append_indent(out, open.size());
      append(out, "}\n");
    }
    if (joint.parent >= 0 && open.empty()) {
      throw core::DataError(fmt::format(
          "BVH write: joints are not in depth-first order: joint '{}' (index {}) has parent {}, "
          "which is not one of its preceding ancestors",
          joint.name, j, joint.parent));
    }
    const size_t depth = open.size();
    append_indent(out, depth);
    append(out, joint.parent < 0 ? "ROOT " : "JOINT ");
    append(out, joint.name);
    out.push_back('\n');
    append_indent(out, depth);
    append(out, "{\n");
    append_offset(out, depth + 1, joint.offset, "joint '" + joint.name + "'");
    if (!joint.channels.empty()) {
      append_indent(out, depth + 1);
      fmt::format_to(std::back_inserter(out), "CHANNELS {}", joint.channels.size());
      for (BvhChannel c : joint.channels) {
        out.push_back(' ');
        append(out, to_string(c));
      }
      out.push_back('\n');
    }
    if (joint.has_end_site) {
      append_indent(out, depth + 1);
      append(out, "End Site\n");
      append_indent(out, depth + 1);
      append(out, "{\n");
      append_offset(out, depth + 2, joint.end_site, "the End Site of '" + joint.name + "'");
      append_indent(out, depth + 1);
      append(out, "}\n");
    }
    open.push_back(static_cast<int>(j));
  }
  while (!open.empty()) {
    open.pop_back();
    append_indent(out, open.size());
    append(out, "}\n");
  }

  append(out, "MOTION\n");
  fmt::format_to(std::back_inserter(out), "Frames: {}\n", clip.num_frames);
  // Shortest round-trip form: fps must survive exactly (1/120 s is not 0.008333).
  fmt::format_to(std::back_inserter(out), "Frame Time: {}\n", clip.frame_time);
  const double* v = clip.motion.data();
  for (int f = 0; f < clip.num_frames; ++f) {
    for (int c = 0; c < nc; ++c, ++v) {
      if (!std::isfinite(*v)) {
        throw core::DataError(
            fmt::format("BVH write: non-finite value at frame {}, channel {}", f, c));
      }
      if (c > 0) out.push_back(' ');
      append_fixed(out, *v);
    }
    out.push_back('\n');
  }
  return out;
}

void write_bvh(const BvhClip& clip, const std::string& path) {
  const std::string text = format_bvh(clip);
  std::ofstream file(path, std::ios::binary);
  if (!file) throw core::IoError("cannot open '" + path + "' for writing");
  file.write(text.data(), static_cast<std::streamsize>(text.size()));
  file.close();
  if (!file) throw core::IoError("error while writing '" + path + "'");
}

}  // namespace aislib::io

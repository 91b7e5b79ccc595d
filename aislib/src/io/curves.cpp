#include "aislib/io/curves.h"

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "aislib/core/error.h"

namespace aislib::io {
namespace {

using core::DataError;
using core::ParseError;
using nlohmann::json;
using nlohmann::ordered_json;

// Blender treats an evaluation time within this many frames of a key as the key itself
// (BKE_fcurve_bezt_binarysearch_index_ex threshold in fcurve_eval_keyframes_interpolate).
constexpr double kOnKeyThreshold = 1e-4;
// The Bézier solver stops once its parameter u moves by less than this (u is in [0, 1]).
constexpr double kSolverTolerance = 1e-15;
constexpr int kSolverMaxIterations = 200;
// Key frames must round to an int; Blender's own limit (MAXFRAME) is about 1e6.
constexpr double kMaxFrame = 1e9;
// Longest frame range a clip may span (as io::kMaxBvhFrames for BVH).
constexpr long long kMaxClipFrames = 10'000'000;

const char* const kInterpolationNames = "CONSTANT, LINEAR, BEZIER";
const char* const kExtrapolationNames = "CONSTANT, LINEAR";
const std::vector<std::string> kHandleTypes = {"FREE", "ALIGNED", "VECTOR", "AUTO", "AUTO_CLAMPED"};
const std::vector<std::string> kEasings = {"AUTO", "EASE_IN", "EASE_OUT", "EASE_IN_OUT"};

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string child_path(const std::string& path, const std::string& name) {
  return path.empty() ? name : path + "." + name;
}

std::string index_path(const std::string& path, size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string shown_path(const std::string& path) { return path.empty() ? "(root)" : path; }

std::string format_number(double v) {
  std::ostringstream ss;
  ss.precision(17);
  ss << v;
  return ss.str();
}

// ---------------------------------------------------------------------------------------------
// Syntax errors: nlohmann's DOM parser only reports a byte offset, so on failure the text is
// parsed again with a SAX handler that only tracks where in the document the parser is, which
// gives the JSON path of the value that could not be read.

class PathTracker : public nlohmann::json_sax<json> {
 public:
  PathTracker(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  bool null() override { return value_done(); }
  bool boolean(bool) override { return value_done(); }
  bool number_integer(number_integer_t) override { return value_done(); }
  bool number_unsigned(number_unsigned_t) override { return value_done(); }
  bool number_float(number_float_t, const string_t&) override { return value_done(); }
  bool string(string_t&) override { return value_done(); }
  bool binary(binary_t&) override { return value_done(); }
  bool start_object(std::size_t) override {
    stack_.push_back({false, 0, ""});
    return true;
  }
  bool key(string_t& k) override {
    stack_.back().key = k;
    stack_.back().has_key = true;
    return true;
  }
  bool end_object() override {
    stack_.pop_back();
    return value_done();
  }
  bool start_array(std::size_t) override {
    stack_.push_back({true, 0, ""});
    return true;
  }
  bool end_array() override {
    stack_.pop_back();
    return value_done();
  }

  bool parse_error(std::size_t position, const std::string& /*last_token*/,
                   const nlohmann::detail::exception& ex) override {
    // The literal the parser stopped in: scan back over number/identifier characters.
    auto literal_char = [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.';
    };
    size_t end = std::min(position, text_.size());
    size_t begin = end;
    while (begin > 0 && literal_char(text_[begin - 1])) --begin;
    while (end < text_.size() && literal_char(text_[end])) ++end;
    const std::string literal = text_.substr(begin, end - begin);
    const int line = 1 + static_cast<int>(std::count(text_.begin(), text_.begin() + begin, '\n'));
    const std::string path = shown_path(current_path());

    auto starts_with = [&](const char* prefix) { return literal.rfind(prefix, 0) == 0; };
    if (starts_with("NaN") || starts_with("Infinity") || starts_with("-Infinity") ||
        starts_with("+Infinity") || starts_with("nan") || starts_with("inf") ||
        starts_with("-inf")) {
      error_.emplace(source_, line,
                     path + ": expected a finite number, got " + literal +
                         " (NaN and Infinity are not valid JSON)");
    } else if (ex.id == 406) {  // out_of_range.406: number overflow
      error_.emplace(source_, line,
                     path + ": expected a finite number, got " + literal + " (overflow)");
    } else {
      std::string what = ex.what();
      // Drop nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 8: ".
      const size_t colon = what.find(": ");
      if (what.rfind("[json.exception.", 0) == 0 && colon != std::string::npos) {
        what = what.substr(colon + 2);
      }
      error_.emplace(source_, line,
                     path + ": invalid JSON at byte " + std::to_string(position) + ": " + what);
    }
    return false;
  }

  const std::optional<ParseError>& error() const { return error_; }

 private:
  struct Level {
    bool is_array;
    size_t count;  ///< elements completed so far (arrays)
    std::string key;
    bool has_key = false;
  };

  // A finished member no longer names the parser's position: errors between members belong to
  // the enclosing object or array.
  bool value_done() {
    if (stack_.empty()) return true;
    if (stack_.back().is_array) {
      ++stack_.back().count;
    } else {
      stack_.back().has_key = false;
    }
    return true;
  }

  std::string current_path() const {
    std::string path;
    for (const auto& level : stack_) {
      if (level.is_array) {
        path = index_path(path, level.count);
      } else if (level.has_key) {
        path = child_path(path, level.key);
      }
    }
    return path;
  }

  const std::string& text_;
  const std::string& source_;
  std::vector<Level> stack_;
  std::optional<ParseError> error_;
};

json parse_json(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::exception& ex) {
    PathTracker tracker(text, source);
    json::sax_parse(text, &tracker);
    if (tracker.error()) throw *tracker.error();
    throw ParseError(source, 0, std::string("invalid JSON: ") + ex.what());
  }
}

// ---------------------------------------------------------------------------------------------
// Schema checks. Every failure names the JSON path of the offending value; JSON values carry no
// line numbers once parsed, so these errors use line 0.

class SchemaReader {
 public:
  explicit SchemaReader(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw ParseError(source_, 0, shown_path(path) + ": " + what);
  }

  void expect_object(const json& v, const std::string& path) const {
    if (!v.is_object()) fail(path, std::string("expected an object, got ") + v.type_name());
  }

  const json& field(const json& object, const std::string& path, const char* name) const {
    const auto it = object.find(name);
    if (it == object.end()) fail(child_path(path, name), "missing required field");
    return *it;
  }

  const json* optional_field(const json& object, const char* name) const {
    const auto it = object.find(name);
    return it == object.end() ? nullptr : &*it;
  }

  double number(const json& v, const std::string& path) const {
    if (!v.is_number()) fail(path, std::string("expected a number, got ") + v.type_name());
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(path, "expected a finite number, got " + format_number(x));
    return x;
  }

  int integer(const json& v, const std::string& path) const {
    const double x = number(v, path);
    if (x != std::floor(x) || std::fabs(x) > 2147483647.0) {
      fail(path, "expected an integer, got " + format_number(x));
    }
    return static_cast<int>(x);
  }

  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) fail(path, std::string("expected a string, got ") + v.type_name());
    return v.get<std::string>();
  }

  const json& array(const json& v, const std::string& path) const {
    if (!v.is_array()) fail(path, std::string("expected an array, got ") + v.type_name());
    return v;
  }

  std::array<double, 2> point(const json& v, const std::string& path) const {
    array(v, path);
    if (v.size() != 2) {
      fail(path,
           "expected [frame, value] (2 numbers), got " + std::to_string(v.size()) + " elements");
    }
    return {number(v[0], index_path(path, 0)), number(v[1], index_path(path, 1))};
  }

  std::string name(const json& v, const std::string& path, const std::vector<std::string>& known,
                   const char* what) const {
    const std::string s = string(v, path);
    if (std::find(known.begin(), known.end(), s) == known.end()) {
      fail(path, std::string("unknown ") + what + " \"" + s + "\" (known: " + join(known) + ")");
    }
    return s;
  }

 private:
  const std::string& source_;
};

KeyInterpolation parse_interpolation(const SchemaReader& r, const json& v,
                                     const std::string& path) {
  const std::string s = r.string(v, path);
  if (s == "CONSTANT") return KeyInterpolation::kConstant;
  if (s == "LINEAR") return KeyInterpolation::kLinear;
  if (s == "BEZIER") return KeyInterpolation::kBezier;
  r.fail(path, "unknown interpolation \"" + s + "\" (known: " + kInterpolationNames + ")");
}

CurveExtrapolation parse_extrapolation(const SchemaReader& r, const json& v,
                                       const std::string& path) {
  const std::string s = r.string(v, path);
  if (s == "CONSTANT") return CurveExtrapolation::kConstant;
  if (s == "LINEAR") return CurveExtrapolation::kLinear;
  r.fail(path, "unknown extrapolation \"" + s + "\" (known: " + kExtrapolationNames + ")");
}

CurveKey parse_key(const SchemaReader& r, const json& v, const std::string& path) {
  r.expect_object(v, path);
  CurveKey key;
  key.frame = r.number(r.field(v, path, "frame"), child_path(path, "frame"));
  if (std::fabs(key.frame) > kMaxFrame) {
    r.fail(child_path(path, "frame"), "frame " + format_number(key.frame) + " is out of range");
  }
  key.value = r.number(r.field(v, path, "value"), child_path(path, "value"));
  key.interpolation =
      parse_interpolation(r, r.field(v, path, "interpolation"), child_path(path, "interpolation"));
  key.handle_left = r.point(r.field(v, path, "handle_left"), child_path(path, "handle_left"));
  key.handle_right = r.point(r.field(v, path, "handle_right"), child_path(path, "handle_right"));
  if (const json* t = r.optional_field(v, "handle_left_type")) {
    key.handle_left_type =
        r.name(*t, child_path(path, "handle_left_type"), kHandleTypes, "handle type");
  }
  if (const json* t = r.optional_field(v, "handle_right_type")) {
    key.handle_right_type =
        r.name(*t, child_path(path, "handle_right_type"), kHandleTypes, "handle type");
  }
  if (const json* e = r.optional_field(v, "easing")) {
    key.easing = r.name(*e, child_path(path, "easing"), kEasings, "easing");
  }
  return key;
}

FCurve parse_fcurve(const SchemaReader& r, const json& v, const std::string& path) {
  r.expect_object(v, path);
  FCurve curve;
  curve.data_path = r.string(r.field(v, path, "data_path"), child_path(path, "data_path"));
  curve.array_index = r.integer(r.field(v, path, "array_index"), child_path(path, "array_index"));
  if (curve.array_index < 0) {
    r.fail(child_path(path, "array_index"),
           "expected a non-negative index, got " + std::to_string(curve.array_index));
  }
  if (const json* g = r.optional_field(v, "group"); g && !g->is_null()) {
    curve.group = r.string(*g, child_path(path, "group"));
  }
  curve.extrapolation =
      parse_extrapolation(r, r.field(v, path, "extrapolation"), child_path(path, "extrapolation"));
  const std::string keys_path = child_path(path, "keyframes");
  const json& keys = r.array(r.field(v, path, "keyframes"), keys_path);
  if (keys.empty()) r.fail(keys_path, "expected at least one keyframe");
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string key_path = index_path(keys_path, i);
    curve.keys.push_back(parse_key(r, keys[i], key_path));
    if (i > 0 && !(curve.keys[i].frame > curve.keys[i - 1].frame)) {
      r.fail(child_path(key_path, "frame"),
             "keyframes out of order: frame " + format_number(curve.keys[i].frame) +
                 " does not come after frame " + format_number(curve.keys[i - 1].frame));
    }
  }
  return curve;
}

// Throws DataError naming the first value the reader would reject.
void validate_for_writing(const CurveClip& clip) {
  const std::string who = "cannot write curves '" + clip.name + "': ";
  if (!std::isfinite(clip.fps) || clip.fps <= 0) {
    throw DataError(who + "fps must be a positive finite number, got " + format_number(clip.fps));
  }
  if (clip.frame_end < clip.frame_start) {
    throw DataError(who + "frame_end " + std::to_string(clip.frame_end) + " < frame_start " +
                    std::to_string(clip.frame_start));
  }
  for (size_t c = 0; c < clip.curves.size(); ++c) {
    const FCurve& curve = clip.curves[c];
    const std::string where = who + "fcurves[" + std::to_string(c) + "] (" + curve.data_path + "[" +
                              std::to_string(curve.array_index) + "]): ";
    if (curve.keys.empty()) throw DataError(where + "no keyframes");
    if (curve.array_index < 0) throw DataError(where + "negative array_index");
    for (size_t k = 0; k < curve.keys.size(); ++k) {
      const CurveKey& key = curve.keys[k];
      const double numbers[] = {key.frame,          key.value,           key.handle_left[0],
                                key.handle_left[1], key.handle_right[0], key.handle_right[1]};
      for (double x : numbers) {
        if (!std::isfinite(x)) {
          throw DataError(where + "keyframes[" + std::to_string(k) + "] has a non-finite number");
        }
      }
      if (std::fabs(key.frame) > kMaxFrame) {
        throw DataError(where + "keyframes[" + std::to_string(k) + "] frame out of range");
      }
      if (k > 0 && !(key.frame > curve.keys[k - 1].frame)) {
        throw DataError(where + "keyframes out of order at keyframes[" + std::to_string(k) + "]");
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Output in the exporter's layout: Python's json.dump(indent=1) with its float repr (shortest
// round-trip digits, exponent form when the decimal point is before -4 or after 16 digits).
// nlohmann's own dump also round-trips but does not always pick the shortest digits.

std::string python_float_repr(double x) {
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof(buf), x, std::chars_format::scientific);
  const std::string sci(buf, result.ptr);  // e.g. "-7.223e-03"
  const size_t e = sci.find('e');
  std::string mantissa = sci.substr(0, e);
  const int exponent = std::stoi(sci.substr(e + 1));
  std::string sign;
  if (mantissa[0] == '-') {
    sign = "-";
    mantissa.erase(0, 1);
  }
  std::string digits;
  for (char c : mantissa) {
    if (c != '.') digits += c;
  }
  const int decpt = exponent + 1;  // x = 0.digits * 10^decpt
  const int n = static_cast<int>(digits.size());
  if (decpt <= -4 || decpt > 16) {
    std::string out = sign + digits.substr(0, 1);
    if (n > 1) out += "." + digits.substr(1);
    const int shown = decpt - 1;
    std::string exp_digits = std::to_string(std::abs(shown));
    if (exp_digits.size() < 2) exp_digits = "0" + exp_digits;
    return out + "e" + (shown < 0 ? "-" : "+") + exp_digits;
  }
  if (decpt <= 0) return sign + "0." + std::string(static_cast<size_t>(-decpt), '0') + digits;
  if (decpt >= n) return sign + digits + std::string(static_cast<size_t>(decpt - n), '0') + ".0";
  return sign + digits.substr(0, static_cast<size_t>(decpt)) + "." +
         digits.substr(static_cast<size_t>(decpt));
}

void emit(const ordered_json& v, int depth, std::string& out) {
  const std::string indent(static_cast<size_t>(depth) + 1, ' ');
  const std::string closing_indent(static_cast<size_t>(depth), ' ');
  if (v.is_object() || v.is_array()) {
    const bool object = v.is_object();
    if (v.empty()) {
      out += object ? "{}" : "[]";
      return;
    }
    out += object ? "{\n" : "[\n";
    bool first = true;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (!first) out += ",\n";
      first = false;
      out += indent;
      if (object) out += ordered_json(it.key()).dump(-1, ' ', /*ensure_ascii=*/true) + ": ";
      emit(*it, depth + 1, out);
    }
    out += "\n" + closing_indent + (object ? "}" : "]");
  } else if (v.is_number_float()) {
    out += python_float_repr(v.get<double>());
  } else {
    out += v.dump(-1, ' ', /*ensure_ascii=*/true);  // strings, integers, booleans, null
  }
}

// Blender's BKE_fcurve_correct_bezpart: a handle whose x-length exceeds the segment length is
// shortened along its own direction, so the curve cannot loop back in time.
void correct_bezpart(const std::array<double, 2>& p0, std::array<double, 2>& p1,
                     std::array<double, 2>& p2, const std::array<double, 2>& p3) {
  const double h1x = p0[0] - p1[0], h1y = p0[1] - p1[1];
  const double h2x = p3[0] - p2[0], h2y = p3[1] - p2[1];
  const double len = p3[0] - p0[0];
  const double len1 = std::fabs(h1x), len2 = std::fabs(h2x);
  if (len1 + len2 == 0.0) return;
  if (len1 > len) {
    const double fac = len / len1;
    p1 = {p0[0] - fac * h1x, p0[1] - fac * h1y};
  }
  if (len2 > len) {
    const double fac = len / len2;
    p2 = {p3[0] - fac * h2x, p3[1] - fac * h2y};
  }
}

double bernstein(double a, double b, double c, double d, double u) {
  const double v = 1.0 - u;
  return v * v * v * a + 3.0 * v * v * u * b + 3.0 * v * u * u * c + u * u * u * d;
}

double bernstein_derivative(double a, double b, double c, double d, double u) {
  const double v = 1.0 - u;
  return 3.0 * (v * v * (b - a) + 2.0 * v * u * (c - b) + u * u * (d - c));
}

// fcurve_eval_keyframes_extrapolate: before the first / after the last key.
double extrapolate(const FCurve& curve, double frame, bool before) {
  const CurveKey& end = before ? curve.keys.front() : curve.keys.back();
  if (end.interpolation == KeyInterpolation::kConstant ||
      curve.extrapolation == CurveExtrapolation::kConstant || frame == end.frame) {
    return end.value;
  }
  const double dx = end.frame - frame;
  if (end.interpolation == KeyInterpolation::kLinear) {
    // Blender extends the line through the end key and its neighbour key.
    if (curve.keys.size() == 1) return end.value;
    const CurveKey& neighbour = before ? curve.keys[1] : curve.keys[curve.keys.size() - 2];
    const double run = neighbour.frame - end.frame;
    if (run == 0.0) return end.value;
    return end.value - (neighbour.value - end.value) / run * dx;
  }
  // Bézier end key: the direction of its outer handle. A handle on the wrong side of its key is
  // moved onto the key's frame (as Blender's handle recalculation does), which flattens it.
  std::array<double, 2> handle = before ? end.handle_left : end.handle_right;
  handle[0] = before ? std::min(handle[0], end.frame) : std::max(handle[0], end.frame);
  const double run = end.frame - handle[0];
  if (run == 0.0) return end.value;
  return end.value - (end.value - handle[1]) / run * dx;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* to_string(KeyInterpolation interpolation) {
  switch (interpolation) {
    case KeyInterpolation::kConstant:
      return "CONSTANT";
    case KeyInterpolation::kLinear:
      return "LINEAR";
    case KeyInterpolation::kBezier:
      return "BEZIER";
  }
  return "?";
}

const char* to_string(CurveExtrapolation extrapolation) {
  switch (extrapolation) {
    case CurveExtrapolation::kConstant:
      return "CONSTANT";
    case CurveExtrapolation::kLinear:
      return "LINEAR";
  }
  return "?";
}

bool operator==(const CurveKey& a, const CurveKey& b) {
  return a.frame == b.frame && a.value == b.value && a.interpolation == b.interpolation &&
         a.handle_left == b.handle_left && a.handle_right == b.handle_right &&
         a.handle_left_type == b.handle_left_type && a.handle_right_type == b.handle_right_type &&
         a.easing == b.easing;
}

bool operator==(const FCurve& a, const FCurve& b) {
  return a.data_path == b.data_path && a.array_index == b.array_index && a.group == b.group &&
         a.extrapolation == b.extrapolation && a.keys == b.keys;
}

bool operator==(const CurveClip& a, const CurveClip& b) {
  return a.name == b.name && a.source == b.source && a.source_blend == b.source_blend &&
         a.fps == b.fps && a.frame_start == b.frame_start && a.frame_end == b.frame_end &&
         a.curves == b.curves && a.key_frames == b.key_frames;
}

double bezier_value_at(const std::array<double, 2>& p0, const std::array<double, 2>& p1,
                       const std::array<double, 2>& p2, const std::array<double, 2>& p3,
                       double frame) {
  const double x0 = p0[0], x3 = p3[0];
  if (frame <= x0) return p0[1];
  if (frame >= x3) return p3[1];

  std::array<double, 2> h1 = p1, h2 = p2;
  // Handles stay on their key's side (Blender clamps this when it recalculates handles).
  h1[0] = std::max(h1[0], x0);
  h2[0] = std::min(h2[0], x3);
  correct_bezpart(p0, h1, h2, p3);
  // Rounding in the correction must not push a handle past the segment.
  h1[0] = std::min(h1[0], x3);
  h2[0] = std::max(h2[0], x0);

  // With both handle x in [x0, x3], x(u) is monotone non-decreasing on [0, 1], so the root is
  // bracketed: safeguarded Newton, falling back to bisection whenever a step leaves the bracket.
  // It runs until u itself is pinned down (not just |x(u) - frame| small), because where x'(u)
  // vanishes (fully stretched handles) a tiny x residual can hide a large error in u and y.
  const double a = 0.0, b = h1[0] - x0, c = h2[0] - x0, d = x3 - x0;
  const double target = frame - x0;
  double lo = 0.0, hi = 1.0;
  double u = target / d;
  for (int iter = 0; iter < kSolverMaxIterations; ++iter) {
    const double f = bernstein(a, b, c, d, u) - target;
    if (f == 0.0) break;
    if (f < 0) {
      lo = u;
    } else {
      hi = u;
    }
    const double slope = bernstein_derivative(a, b, c, d, u);
    double next = slope > 0 ? u - f / slope : lo;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool converged = std::fabs(next - u) <= kSolverTolerance || hi - lo <= kSolverTolerance;
    u = next;
    if (converged) break;
  }
  return bernstein(p0[1], h1[1], h2[1], p3[1], u);
}

double FCurve::evaluate(double frame) const {
  if (keys.empty()) {
    throw DataError("cannot evaluate F-curve " + data_path + "[" + std::to_string(array_index) +
                    "]: it has no keys");
  }
  if (!std::isfinite(frame)) {
    throw DataError("cannot evaluate F-curve " + data_path + "[" + std::to_string(array_index) +
                    "] at the non-finite frame " + format_number(frame));
  }
  if (frame <= keys.front().frame) return extrapolate(*this, frame, /*before=*/true);
  if (frame >= keys.back().frame) return extrapolate(*this, frame, /*before=*/false);

  // keys.front().frame < frame < keys.back().frame, so 1 <= i < keys.size().
  const auto it = std::lower_bound(keys.begin(), keys.end(), frame,
                                   [](const CurveKey& k, double f) { return k.frame < f; });
  const size_t i = static_cast<size_t>(it - keys.begin());
  const CurveKey& prev = keys[i - 1];
  const CurveKey& next = keys[i];
  if (next.frame - frame <= kOnKeyThreshold) return next.value;
  if (frame - prev.frame <= kOnKeyThreshold) return prev.value;

  // The interpolation of the key that starts the segment decides.
  switch (prev.interpolation) {
    case KeyInterpolation::kConstant:
      return prev.value;
    case KeyInterpolation::kLinear:
      return prev.value +
             (next.value - prev.value) * (frame - prev.frame) / (next.frame - prev.frame);
    case KeyInterpolation::kBezier: {
      const std::array<double, 2> p0{prev.frame, prev.value}, p3{next.frame, next.value};
      const auto& p1 = prev.handle_right;
      const auto& p2 = next.handle_left;
      // Blender's shortcut for a flat segment (all four y within FLT_EPSILON).
      if (std::fabs(p0[1] - p3[1]) < FLT_EPSILON && std::fabs(p1[1] - p2[1]) < FLT_EPSILON &&
          std::fabs(p2[1] - p3[1]) < FLT_EPSILON) {
        return p0[1];
      }
      return bezier_value_at(p0, p1, p2, p3, frame);
    }
  }
  return prev.value;
}

std::vector<int> curve_key_frames(const std::vector<FCurve>& curves, int frame_start) {
  std::set<int> frames;
  for (const auto& curve : curves) {
    for (const auto& key : curve.keys) {
      frames.insert(static_cast<int>(std::lround(key.frame)) - frame_start);
    }
  }
  return {frames.begin(), frames.end()};
}

CurveClip parse_curves(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  const SchemaReader r(source);
  r.expect_object(root, "");

  CurveClip clip;
  clip.source = source;
  clip.name = r.string(r.field(root, "", "action"), "action");
  if (const json* blend = r.optional_field(root, "source_blend")) {
    clip.source_blend = r.string(*blend, "source_blend");
  }
  clip.fps = r.number(r.field(root, "", "fps"), "fps");
  if (clip.fps <= 0) r.fail("fps", "expected a positive number, got " + format_number(clip.fps));

  const json& range = r.array(r.field(root, "", "frame_range"), "frame_range");
  if (range.size() != 2) {
    r.fail("frame_range",
           "expected [start, end] (2 integers), got " + std::to_string(range.size()) + " elements");
  }
  clip.frame_start = r.integer(range[0], "frame_range[0]");
  clip.frame_end = r.integer(range[1], "frame_range[1]");
  if (clip.frame_end < clip.frame_start) {
    r.fail("frame_range", "end " + std::to_string(clip.frame_end) + " is before start " +
                              std::to_string(clip.frame_start));
  }
  // Key frames (|f| <= kMaxFrame) minus frame_start must fit an int, and sampling allocates a
  // value per frame: an absurd range is an error, not an attempt.
  for (int i = 0; i < 2; ++i) {
    const int f = i == 0 ? clip.frame_start : clip.frame_end;
    if (std::fabs(static_cast<double>(f)) > kMaxFrame) {
      r.fail(index_path("frame_range", static_cast<size_t>(i)),
             "frame " + std::to_string(f) + " is out of range");
    }
  }
  const long long span = static_cast<long long>(clip.frame_end) - clip.frame_start + 1;
  if (span > kMaxClipFrames) {
    r.fail("frame_range", "spans " + std::to_string(span) + " frames; at most " +
                              std::to_string(kMaxClipFrames) + " are supported");
  }

  const json& curves = r.array(r.field(root, "", "fcurves"), "fcurves");
  for (size_t c = 0; c < curves.size(); ++c) {
    clip.curves.push_back(parse_fcurve(r, curves[c], index_path("fcurves", c)));
  }
  clip.key_frames = curve_key_frames(clip.curves, clip.frame_start);

  // The exporter's own union of key frames must agree with the keys.
  if (const json* listed = r.optional_field(root, "key_frames_union")) {
    r.array(*listed, "key_frames_union");
    std::set<int> file_frames;
    for (size_t i = 0; i < listed->size(); ++i) {
      const std::string path = index_path("key_frames_union", i);
      const double f = r.number((*listed)[i], path);
      if (std::fabs(f) > kMaxFrame) r.fail(path, "frame " + format_number(f) + " is out of range");
      file_frames.insert(static_cast<int>(std::lround(f)));
    }
    std::set<int> key_frames;
    for (int k : clip.key_frames) key_frames.insert(k + clip.frame_start);
    for (int f : file_frames) {
      if (!key_frames.count(f)) {
        r.fail("key_frames_union", "frame " + std::to_string(f) + " is listed but no key is on it");
      }
    }
    for (int f : key_frames) {
      if (!file_frames.count(f)) {
        r.fail("key_frames_union",
               "frame " + std::to_string(f) + " carries a key but is not listed");
      }
    }
  }
  return clip;
}

CurveClip read_curves(const std::string& path) {
  return parse_curves(core::read_text_file(path), path);
}

std::string format_curves(const CurveClip& clip) {
  validate_for_writing(clip);
  // Field order follows the exporter's, so a re-written file diffs cleanly against the original.
  ordered_json root;
  if (!clip.source_blend.empty()) root["source_blend"] = clip.source_blend;
  root["action"] = clip.name;
  root["fps"] = clip.fps;
  root["frame_range"] = {clip.frame_start, clip.frame_end};
  ordered_json frames = ordered_json::array();
  for (int k : curve_key_frames(clip.curves, clip.frame_start)) {
    frames.push_back(static_cast<double>(k + clip.frame_start));
  }
  root["key_frames_union"] = frames;
  ordered_json curves = ordered_json::array();
  for (const auto& curve : clip.curves) {
    ordered_json c;
    c["data_path"] = curve.data_path;
    c["array_index"] = curve.array_index;
    c["group"] = curve.group ? ordered_json(*curve.group) : ordered_json(nullptr);
    c["extrapolation"] = to_string(curve.extrapolation);
    ordered_json keys = ordered_json::array();
    for (const auto& key : curve.keys) {
      ordered_json k;
      k["frame"] = key.frame;
      k["value"] = key.value;
      k["interpolation"] = to_string(key.interpolation);
      k["handle_left"] = {key.handle_left[0], key.handle_left[1]};
      k["handle_right"] = {key.handle_right[0], key.handle_right[1]};
      if (!key.handle_left_type.empty()) k["handle_left_type"] = key.handle_left_type;
      if (!key.handle_right_type.empty()) k["handle_right_type"] = key.handle_right_type;
      if (!key.easing.empty()) k["easing"] = key.easing;
      keys.push_back(std::move(k));
    }
    c["keyframes"] = std::move(keys);
    curves.push_back(std::move(c));
  }
  root["fcurves"] = std::move(curves);
  std::string text;
  emit(root, 0, text);
  return text;
}

void write_curves(const CurveClip& clip, const std::string& path) {
  const std::string text = format_curves(clip);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw core::IoError("cannot open '" + path + "' for writing");
  out << text;
  out.close();
  if (!out) throw core::IoError("error while writing '" + path + "'");
}

std::vector<double> sample(const FCurve& curve, int start, int end) {
  std::vector<double> values;
  if (end < start) return values;
  values.reserve(static_cast<size_t>(end - start) + 1);
  for (int f = start; f <= end; ++f) values.push_back(curve.evaluate(f));
  return values;
}

std::vector<std::vector<double>> sample_clip(const CurveClip& clip) {
  std::vector<std::vector<double>> values;
  values.reserve(clip.curves.size());
  for (const auto& curve : clip.curves) {
    values.push_back(sample(curve, clip.frame_start, clip.frame_end));
  }
  return values;
}

const FCurve* find_curve(const CurveClip& clip, const std::string& data_path, int array_index) {
  for (const auto& curve : clip.curves) {
    if (curve.data_path == data_path && curve.array_index == array_index) return &curve;
  }
  return nullptr;
}

}  // namespace aislib::io

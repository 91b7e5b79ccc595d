#pragma once
// Keyframe-curve files (Blender F-curves exported as *.keys.json). Torch-free.
// Format, evaluation rules and error messages: docs/io_curves.md.

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace aislib::io {

enum class KeyInterpolation { kConstant, kLinear, kBezier };
enum class CurveExtrapolation { kConstant, kLinear };

struct CurveKey {
  double frame = 0;
  double value = 0;
  KeyInterpolation interpolation = KeyInterpolation::kBezier;  ///< of the segment that starts here
  std::array<double, 2> handle_left{0, 0};                     ///< (frame, value)
  std::array<double, 2> handle_right{0, 0};                    ///< (frame, value)
  /// Blender's handle types (FREE, ALIGNED, VECTOR, AUTO, AUTO_CLAMPED) and easing (AUTO, EASE_IN,
  /// EASE_OUT, EASE_IN_OUT). Informational only: the exporter has already resolved them into the
  /// handle coordinates. Empty when the file omits them (and then not written back).
  std::string handle_left_type;
  std::string handle_right_type;
  std::string easing;
};

struct FCurve {
  std::string data_path;  ///< e.g. pose.bones["Hips"].rotation_quaternion
  int array_index = 0;
  std::optional<std::string> group;  ///< Blender action group; the file's null is std::nullopt
  CurveExtrapolation extrapolation = CurveExtrapolation::kConstant;
  std::vector<CurveKey> keys;  ///< sorted by frame, strictly increasing

  /// Evaluates the curve at a (fractional) frame as Blender does: Bézier segments are solved
  /// for the parameter whose x equals the frame, then y is returned. Throws DataError when the
  /// curve has no keys or the frame is not finite.
  double evaluate(double frame) const;
};

struct CurveClip {
  std::string name;          ///< action name
  std::string source;        ///< file path
  std::string source_blend;  ///< the .blend the action was exported from; empty if not given
  double fps = 24;
  int frame_start = 0;
  int frame_end = 0;  ///< inclusive
  std::vector<FCurve> curves;
  /// Every integer frame (relative to frame_start) that carries a key on any curve: the animator's
  /// production keypose schedule. Always sorted and unique. Derived from the curves (key frames
  /// rounded to the nearest integer); may hold frames outside [0, num_frames()) if the animator
  /// keyed outside the frame range (none of the shipped files do).
  std::vector<int> key_frames;

  int num_frames() const { return frame_end - frame_start + 1; }
};

bool operator==(const CurveKey& a, const CurveKey& b);
bool operator==(const FCurve& a, const FCurve& b);
/// Compares every field, including source and key_frames.
bool operator==(const CurveClip& a, const CurveClip& b);
inline bool operator!=(const CurveKey& a, const CurveKey& b) { return !(a == b); }
inline bool operator!=(const FCurve& a, const FCurve& b) { return !(a == b); }
inline bool operator!=(const CurveClip& a, const CurveClip& b) { return !(a == b); }

/// Reads a *.keys.json file. Errors name the file and the JSON path of the bad value.
CurveClip read_curves(const std::string& path);
CurveClip parse_curves(const std::string& text, const std::string& source);
/// Writes the same JSON format (readable by read_curves). key_frames_union is recomputed from the
/// curves. Throws DataError for a clip the reader would reject (non-finite numbers, keys out of
/// order, a curve without keys, fps <= 0, frame_end < frame_start).
std::string format_curves(const CurveClip& clip);
void write_curves(const CurveClip& clip, const std::string& path);

/// The keypose schedule of a set of curves: every key frame rounded to the nearest integer, minus
/// frame_start, sorted and unique (what CurveClip::key_frames holds).
std::vector<int> curve_key_frames(const std::vector<FCurve>& curves, int frame_start);

/// Values of the curve at every integer frame start..end (inclusive); empty when end < start.
std::vector<double> sample(const FCurve& curve, int start, int end);
/// Every curve sampled over the clip's frame range: result[c][f] is curves[c] at frame_start + f.
std::vector<std::vector<double>> sample_clip(const CurveClip& clip);
/// The curve with this data_path and array_index, or nullptr.
const FCurve* find_curve(const CurveClip& clip, const std::string& data_path, int array_index);

const char* to_string(KeyInterpolation interpolation);    ///< "CONSTANT", "LINEAR", "BEZIER"
const char* to_string(CurveExtrapolation extrapolation);  ///< "CONSTANT", "LINEAR"

/// Cubic Bézier helper: solves x(u) = frame for u in [0,1] on the segment (p0, p1, p2, p3) with
/// monotone x, then returns y(u). Exposed for tests. The handles p1, p2 are first corrected as
/// Blender does (each handle's x-length is clamped to the segment length, keeping its direction,
/// and a handle on the wrong side of its key is moved onto the key's frame), which makes x(u)
/// monotone. Frames outside [p0.x, p3.x] give the end values.
double bezier_value_at(const std::array<double, 2>& p0, const std::array<double, 2>& p1,
                       const std::array<double, 2>& p2, const std::array<double, 2>& p3,
                       double frame);

}  // namespace aislib::io

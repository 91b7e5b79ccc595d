#pragma once
// Keyframe-curve files (Blender F-curves exported as *.keys.json). Torch-free.

#include <array>
#include <map>
#include <string>
#include <vector>

namespace aislib::io {

enum class KeyInterpolation { kConstant, kLinear, kBezier };
enum class CurveExtrapolation { kConstant, kLinear };

struct CurveKey {
  double frame = 0;
  double value = 0;
  KeyInterpolation interpolation = KeyInterpolation::kBezier;  ///< of the segment that starts here
  std::array<double, 2> handle_left{0, 0};   ///< (frame, value)
  std::array<double, 2> handle_right{0, 0};  ///< (frame, value)
};

struct FCurve {
  std::string data_path;  ///< e.g. pose.bones["Hips"].rotation_quaternion
  int array_index = 0;
  CurveExtrapolation extrapolation = CurveExtrapolation::kConstant;
  std::vector<CurveKey> keys;  ///< sorted by frame

  /// Evaluates the curve at a (fractional) frame as Blender does: Bézier segments are solved
  /// for the parameter whose x equals the frame, then y is returned.
  double evaluate(double frame) const;
};

struct CurveClip {
  std::string name;    ///< action name
  std::string source;  ///< file path
  double fps = 24;
  int frame_start = 0;
  int frame_end = 0;  ///< inclusive
  std::vector<FCurve> curves;
  /// Every integer frame (relative to frame_start) that carries a key on any curve: the animator's
  /// production keypose schedule. Always sorted and unique.
  std::vector<int> key_frames;

  int num_frames() const { return frame_end - frame_start + 1; }
};

/// Reads a *.keys.json file. Errors name the file and the JSON path of the bad value.
CurveClip read_curves(const std::string& path);
CurveClip parse_curves(const std::string& text, const std::string& source);
/// Writes the same JSON format (readable by read_curves).
std::string format_curves(const CurveClip& clip);
void write_curves(const CurveClip& clip, const std::string& path);

/// Cubic Bézier helper: solves x(u) = frame for u in [0,1] on the segment (p0, p1, p2, p3) with
/// monotone x, then returns y(u). Exposed for tests.
double bezier_value_at(const std::array<double, 2>& p0, const std::array<double, 2>& p1,
                       const std::array<double, 2>& p2, const std::array<double, 2>& p3,
                       double frame);

}  // namespace aislib::io

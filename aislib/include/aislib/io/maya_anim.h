#pragma once
// Maya ASCII animation curves (.anim, the animImportExport plug-in's format). Torch-free.
// Grammar written (see docs/infer.md): a header of `keyword value;` lines (animVersion,
// mayaVersion, timeUnit, linearUnit, angularUnit, startTime, endTime), then per animated
// attribute
//   anim <attrPath> <attrName> <node> 0 1 <attrIndex>;
//   animData {
//     input time; output linear|angular|unitless; weighted 0;
//     preInfinity constant; postInfinity constant;
//     keys {
//       <time> <value> <inTangent> <outTangent> <tanLocked> <weightLocked> <breakdown>;
//     }
//   }

#include <string>
#include <vector>

namespace aislib::io {

enum class AnimOutput { kLinear, kAngular, kUnitless };

struct AnimKey {
  double time = 0;                     ///< in timeUnit frames
  double value = 0;                    ///< linearUnit / angularUnit / unitless
  std::string in_tangent = "linear";   ///< linear | spline | clamped | flat | step | auto ...
  std::string out_tangent = "linear";  ///< "step" for stepped (discrete) curves
  bool breakdown = false;
};

struct AnimCurve {
  std::string node;       ///< e.g. "Hips"
  std::string attr_path;  ///< e.g. "rotate.rotateX"
  std::string attr_name;  ///< e.g. "rotateX"
  int attr_index = 0;     ///< index of this curve among the node's animated attributes
  AnimOutput output = AnimOutput::kLinear;
  std::vector<AnimKey> keys;  ///< strictly increasing time
};

struct AnimFile {
  double fps = 24;
  std::string linear_unit = "cm";
  std::string angular_unit = "deg";
  double start_time = 0;
  double end_time = 0;
  std::vector<AnimCurve> curves;
};

/// Maya's name of a frame rate, from the format's documented set: 15 game, 24 film, 25 pal,
/// 30 ntsc, 48 show, 50 palf, 60 ntscf. Throws DataError for any other rate.
std::string maya_time_unit(double fps);

/// The file's text. Throws DataError on a curve without keys, keys out of order or non-finite
/// values, and on names with whitespace or ';'.
std::string format_maya_anim(const AnimFile& file);
void write_maya_anim(const AnimFile& file, const std::string& path);

const char* to_string(AnimOutput output);  ///< "linear", "angular", "unitless"

}  // namespace aislib::io

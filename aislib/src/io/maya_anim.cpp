#include "aislib/io/maya_anim.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>

#include "aislib/core/error.h"

namespace aislib::io {
namespace {

/// Shortest text that reads back to the same double.
std::string number(double v) {
  if (v == 0) return "0";  // also turns -0 into 0
  return fmt::format("{}", v);
}

void check_name(const std::string& name, const std::string& what) {
  if (name.empty() || name.find_first_of(" \t\r\n;{}") != std::string::npos) {
    throw core::DataError(".anim: " + what + " '" + name +
                          "' is empty or holds whitespace, ';' or braces");
  }
}

}  // namespace

const char* to_string(AnimOutput output) {
  switch (output) {
    case AnimOutput::kLinear:
      return "linear";
    case AnimOutput::kAngular:
      return "angular";
    default:
      return "unitless";
  }
}

std::string maya_time_unit(double fps) {
  const double r = std::round(fps);
  if (!(std::abs(fps - r) < 1e-6))
    throw core::DataError(fmt::format(".anim: Maya has no time unit for {} fps", fps));
  const int n = static_cast<int>(r);
  switch (n) {
    case 15:
      return "game";
    case 24:
      return "film";
    case 25:
      return "pal";
    case 30:
      return "ntsc";
    case 48:
      return "show";
    case 50:
      return "palf";
    case 60:
      return "ntscf";
    default:
      break;
  }
  throw core::DataError(fmt::format(".anim: Maya has no time unit for {} fps", fps));
}

std::string format_maya_anim(const AnimFile& file) {
  std::string out;
  out += "animVersion 1.1;\n";
  out += "mayaVersion 2020;\n";
  out += "timeUnit " + maya_time_unit(file.fps) + ";\n";
  check_name(file.linear_unit, "linearUnit");
  check_name(file.angular_unit, "angularUnit");
  out += "linearUnit " + file.linear_unit + ";\n";
  out += "angularUnit " + file.angular_unit + ";\n";
  out += "startTime " + number(file.start_time) + ";\n";
  out += "endTime " + number(file.end_time) + ";\n";
  for (const auto& c : file.curves) {
    check_name(c.node, "node");
    check_name(c.attr_path, "attribute path");
    check_name(c.attr_name, "attribute name");
    const std::string where = ".anim: curve " + c.node + "." + c.attr_path;
    if (c.keys.empty()) throw core::DataError(where + " has no keys");
    out += fmt::format("anim {} {} {} 0 1 {};\n", c.attr_path, c.attr_name, c.node, c.attr_index);
    out += "animData {\n  input time;\n";
    out += std::string("  output ") + to_string(c.output) + ";\n";
    out += "  weighted 0;\n  preInfinity constant;\n  postInfinity constant;\n  keys {\n";
    for (size_t k = 0; k < c.keys.size(); ++k) {
      const auto& key = c.keys[k];
      if (!std::isfinite(key.time) || !std::isfinite(key.value))
        throw core::DataError(where + " has a non-finite key");
      if (k > 0 && !(key.time > c.keys[k - 1].time))
        throw core::DataError(where + ": keys out of order");
      check_name(key.in_tangent, "tangent type");
      check_name(key.out_tangent, "tangent type");
      out += fmt::format("    {} {} {} {} 1 1 {};\n", number(key.time), number(key.value),
                         key.in_tangent, key.out_tangent, key.breakdown ? 1 : 0);
    }
    out += "  }\n}\n";
  }
  return out;
}

void write_maya_anim(const AnimFile& file, const std::string& path) {
  const std::string text = format_maya_anim(file);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw core::IoError("cannot open '" + path + "' for writing");
  out << text;
  if (!out) throw core::IoError("error while writing '" + path + "'");
}

}  // namespace aislib::io

#include "aislib/config/paths.h"

#include <algorithm>

namespace aislib::config {

std::string path_component_problem(const std::string& name) {
  if (name.empty()) return "must not be empty (it names an output folder)";
  if (name == "." || name == "..") {
    return "must not be '" + name + "': output paths from a config stay under the run directory";
  }
  if (name.find_first_of("/\\") != std::string::npos) {
    return "'" + name +
           "' is not a plain name: output paths from a config stay under the run "
           "directory (no '/', '..' or absolute paths; give other places on the command line)";
  }
  if (std::any_of(name.begin(), name.end(),
                  [](unsigned char c) { return c < 0x20 || c == 0x7f; })) {
    return "must not hold control characters (it names an output folder)";
  }
  if (name.size() > 255) return "is longer than 255 bytes (it names an output folder)";
  return "";
}

std::string relative_path_problem(const std::string& path) {
  if (path.empty()) return path_component_problem(path);
  std::string::size_type begin = 0;
  while (true) {
    const auto end = path.find('/', begin);
    const std::string part = path.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    if (part.empty() || part == "." || part == ".." || part.find('\\') != std::string::npos) {
      return "'" + path +
             "' is not a relative path of plain names: output paths from a config stay under the run "
             "directory (no '..', empty parts or absolute paths; give other places on the command line)";
    }
    if (auto problem = path_component_problem(part); !problem.empty()) return problem;
    if (end == std::string::npos) return "";
    begin = end + 1;
  }
}

std::string path_component(Section& section, const std::string& key, const std::string& fallback,
                           bool nested) {
  const bool present = section.has(key);
  const std::string value = section.string(key, fallback);
  if (!present) return value;
  const std::string problem = nested ? relative_path_problem(value) : path_component_problem(value);
  if (problem.empty()) return value;
  section.report(key, problem);
  return fallback;
}

}  // namespace aislib::config

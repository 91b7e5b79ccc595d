#pragma once
#include <string>

namespace ais {
/// This executable's absolute path (/proc/self/exe); "" if it cannot be read. `ais run --jobs`
/// starts its trainings with it, `ais tune` passes it to the Python search.
std::string self_path();
}  // namespace ais

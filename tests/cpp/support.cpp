#include "support.h"

#include <filesystem>

namespace aislib::testing {
std::string data_dir() {
  const std::string dir = AISLIB_DATA_DIR;
  if (!std::filesystem::is_directory(dir)) {
    FAIL("the shared data folder is missing: expected "
         << dir << " (clone the project beside ../shared so that ../shared/data exists)");
  }
  return dir;
}
}  // namespace aislib::testing

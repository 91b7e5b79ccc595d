#pragma once
// Include this instead of <catch2/catch.hpp> in tests that use torch: Debian's c10 logs through
// glog, whose CHECK macro collides with Catch2's.
#include <torch/torch.h>
#undef CHECK
#include <catch2/catch.hpp>
#include <string>

namespace aislib::testing {
/// The shared data folder; fails the test (never skips) when it is missing.
std::string data_dir();
}  // namespace aislib::testing

#pragma once
// Include this instead of <catch2/catch.hpp> in tests that use torch: Debian's c10 logs through
// glog, whose CHECK macro collides with Catch2's.
#include <torch/torch.h>
#undef CHECK
#include <sys/types.h>

#include <catch2/catch.hpp>
#include <string>
#include <vector>

namespace aislib::testing {
/// The shared data folder; fails the test (never skips) when it is missing.
std::string data_dir();

/// A fresh, empty folder <tmp>/<prefix>_<name>_<pid> (removed first if it exists).
std::string temp_dir(const std::string& prefix, const std::string& name);

/// Runs the `ais` binary built beside the tests with `args`. Waits and returns its exit code
/// (128 + the signal when one killed it); with `pid`, returns 0 at once and stores the child's
/// pid there for the caller to wait on.
int run_ais(const std::vector<std::string>& args, pid_t* pid = nullptr);
}  // namespace aislib::testing

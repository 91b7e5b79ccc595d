#pragma once
// Include this instead of <catch2/catch.hpp> in tests that use torch: Debian's c10 logs through
// glog, whose CHECK macro collides with Catch2's.
#include <torch/torch.h>
#undef CHECK

#include <catch2/catch.hpp>

#include "support_files.h"

// Puts torch's intra-op thread count back when a test that changes it ends, even by REQUIRE.
struct ThreadsRestored {
  int previous = torch::get_num_threads();
  ThreadsRestored() = default;
  ThreadsRestored(const ThreadsRestored&) = delete;
  ThreadsRestored& operator=(const ThreadsRestored&) = delete;
  ~ThreadsRestored() { torch::set_num_threads(previous); }
};

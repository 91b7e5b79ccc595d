#pragma once
// Include this instead of <catch2/catch.hpp> in tests that use torch: Debian's c10 logs through
// glog, whose CHECK macro collides with Catch2's.
#include <torch/torch.h>
#undef CHECK

#include <catch2/catch.hpp>

#include "support_files.h"

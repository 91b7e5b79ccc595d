#include <atomic>
#include <catch2/catch.hpp>
#include <stdexcept>
#include <vector>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/core/threads.h"

using namespace aislib::core;

TEST_CASE("log levels parse and unknown names list the known ones", "[core]") {
  CHECK(parse_log_level("debug") == LogLevel::kDebug);
  CHECK(parse_log_level("off") == LogLevel::kOff);
  CHECK_THROWS_WITH(parse_log_level("loud"),
                    Catch::Contains("known: trace, debug, info, warn, error, off"));
  set_log_level(LogLevel::kError);
  CHECK(log_level() == LogLevel::kError);
  set_log_level(LogLevel::kWarn);
}

TEST_CASE("parse errors name file and line", "[core]") {
  ParseError e("a.bvh", 12, "expected a number");
  CHECK(std::string(e.what()) == "a.bvh:12: expected a number");
  CHECK(e.error_class() == ErrorClass::kParse);
  CHECK_THROWS_WITH(read_text_file("/nonexistent/x"), Catch::Contains("/nonexistent/x"));
}

TEST_CASE("parallel_for runs every index once and rethrows after all have run", "[core]") {
  for (int threads : {1, 3, 0}) {
    std::vector<std::atomic<int>> runs(37);
    parallel_for(runs.size(), threads, [&](size_t i) { ++runs[i]; });
    for (auto& r : runs) CHECK(r.load() == 1);
  }
  std::vector<std::atomic<int>> runs(10);
  CHECK_THROWS_WITH(parallel_for(runs.size(), 2,
                                 [&](size_t i) {
                                   ++runs[i];
                                   if (i == 4) throw std::runtime_error("clip 4 is bad");
                                 }),
                    "clip 4 is bad");
  for (auto& r : runs) CHECK(r.load() == 1);
  parallel_for(0, 2, [](size_t) { FAIL("no index to run"); });
}

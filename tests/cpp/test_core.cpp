#include <catch2/catch.hpp>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"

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

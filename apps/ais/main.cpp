// The ais command-line tool: one CLI11 subcommand per task.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/logging.h"
#include "aislib/core/threads.h"
#include "commands.h"

int main(int argc, char** argv) {
  aislib::core::tune_allocator();
  ais::set_command_line(argc, argv);
  CLI::App app{"aislib: neural motion in-betweening of keyframe animation (AIS-BiLSTM)"};
  app.require_subcommand(1);
  std::string log_level;
  app.add_option("--log-level", log_level,
                 "trace|debug|info|warn|error|off (default: $AISLIB_LOG or info)");
  int threads = 0;
  app.add_option("--threads", threads,
                 "torch intra-op threads (default 0: $OMP_NUM_THREADS, else all cores; "
                 "train.threads and eval --threads override it)")
      ->check(CLI::NonNegativeNumber);
  app.parse_complete_callback([&] {
    if (!log_level.empty()) aislib::core::set_log_level(aislib::core::parse_log_level(log_level));
    aislib::core::use_threads(threads);
  });
  ais::register_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Also CLI::RuntimeError, which subcommands throw to exit with a code (130 when interrupted).
    return app.exit(e);

  } catch (const aislib::core::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return static_cast<int>(e.error_class());
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

#pragma once
// A progress line for long jobs: done/total, rate, ETA and a caller's text. On a terminal it
// rewrites one line on stderr; otherwise (CI logs) it logs a line every `log_seconds`.

#include <chrono>
#include <cstdint>
#include <string>

namespace aislib::core {

class Progress {
 public:
  /// `unit` names what is counted for the rate ("steps", "windows").
  Progress(std::string label, int64_t total, std::string unit, bool quiet = false, double log_seconds = 10.0);
  ~Progress();
  /// Reports `done` items and `rate_count` units so far (rate = rate_count / elapsed).
  void update(int64_t done, const std::string& text = "", double rate_count = -1);
  /// Ends the line (prints a final report unless quiet).
  void finish(const std::string& text = "");
  static std::string format_duration(double seconds);

 private:
  std::string label_, unit_;
  int64_t total_;
  int64_t first_done_ = -1;
  bool quiet_, tty_, finished_ = false;
  double log_seconds_;
  std::chrono::steady_clock::time_point start_, last_print_;
  std::string last_line_;
};

}  // namespace aislib::core

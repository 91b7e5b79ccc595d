#include "aislib/core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include <fmt/format.h>

#include "aislib/core/logging.h"

namespace aislib::core {

Progress::Progress(std::string label, int64_t total, std::string unit, bool quiet, double log_seconds)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      quiet_(quiet),
      tty_(isatty(STDERR_FILENO) != 0),
      log_seconds_(log_seconds),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() {
  if (!finished_ && tty_ && !quiet_ && !last_line_.empty()) std::fputc('\n', stderr);
}

std::string Progress::format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const auto total = static_cast<int64_t>(std::lround(s));
  if (total >= 3600) return fmt::format("{}h{:02}m", total / 3600, (total % 3600) / 60);
  if (total >= 60) return fmt::format("{}m{:02}s", total / 60, total % 60);
  return fmt::format("{}s", total);
}

void Progress::update(int64_t done, const std::string& text, double rate_count) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  if (first_done_ < 0) first_done_ = done;
  const double since_print = std::chrono::duration<double>(now - last_print_).count();
  const bool last = done >= total_;
  if (!last && since_print < (tty_ ? 0.25 : log_seconds_)) return;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double per_item = done > first_done_ ? elapsed / static_cast<double>(done - first_done_) : NAN;
  const double eta = per_item * static_cast<double>(total_ - done);
  const double rate = elapsed > 0 ? (rate_count >= 0 ? rate_count : static_cast<double>(done - first_done_)) / elapsed : 0;
  last_line_ = fmt::format("{} {}/{} {} {:.1f} {}/s ETA {}", label_, done, total_, text, rate, unit_,
                           format_duration(eta));
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K", last_line_.c_str());
    std::fflush(stderr);
  } else {
    log_info("{}", last_line_);
  }
}

void Progress::finish(const std::string& text) {
  if (finished_) return;
  finished_ = true;
  if (quiet_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_ && !last_line_.empty()) std::fputc('\n', stderr);
  log_info("{} done in {} {}", label_, format_duration(elapsed), text);
}

}  // namespace aislib::core

#pragma once
// The one logging wrapper. spdlog stays private to aislib/src/core/logging.cpp.

#include <fmt/format.h>

#include <string>

namespace aislib::core {

enum class LogLevel { kTrace, kDebug, kInfo, kWarn, kError, kOff };

/// Parses "trace|debug|info|warn|error|off"; throws std::invalid_argument listing the valid names.
LogLevel parse_log_level(const std::string& name);

/// Sets the level. Called by the CLI from --log-level; otherwise AISLIB_LOG is read at first use.
void set_log_level(LogLevel level);
LogLevel log_level();

void log_message(LogLevel level, const std::string& message);

template <typename... Args>
void log_info(fmt::format_string<Args...> f, Args&&... args) {
  if (log_level() <= LogLevel::kInfo) {
    log_message(LogLevel::kInfo, fmt::format(f, std::forward<Args>(args)...));
  }
}
template <typename... Args>
void log_debug(fmt::format_string<Args...> f, Args&&... args) {
  if (log_level() <= LogLevel::kDebug) {
    log_message(LogLevel::kDebug, fmt::format(f, std::forward<Args>(args)...));
  }
}
template <typename... Args>
void log_warn(fmt::format_string<Args...> f, Args&&... args) {
  if (log_level() <= LogLevel::kWarn) {
    log_message(LogLevel::kWarn, fmt::format(f, std::forward<Args>(args)...));
  }
}
template <typename... Args>
void log_error(fmt::format_string<Args...> f, Args&&... args) {
  if (log_level() <= LogLevel::kError) {
    log_message(LogLevel::kError, fmt::format(f, std::forward<Args>(args)...));
  }
}

}  // namespace aislib::core

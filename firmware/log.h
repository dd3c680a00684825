#pragma once
// The service's log: one line per message on stderr, prefixed with the
// syslog level in angle brackets ("<4>camera: ...") so that journald files
// each line at its level (SyslogLevelPrefix=, on by default). Per-frame
// problems are never logged one by one: they become counters that the
// service reports periodically (see service.cpp).

#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace lenslet::firmware {

enum class LogLevel { Error = 3, Warning = 4, Notice = 5, Info = 6, Debug = 7 };

// Writes one line; thread-safe (a single write(2) per line).
void logLine(LogLevel level, std::string_view message);

template <typename... Args>
void logError(fmt::format_string<Args...> format, Args&&... args) {
  logLine(LogLevel::Error, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void logWarning(fmt::format_string<Args...> format, Args&&... args) {
  logLine(LogLevel::Warning, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void logNotice(fmt::format_string<Args...> format, Args&&... args) {
  logLine(LogLevel::Notice, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void logInfo(fmt::format_string<Args...> format, Args&&... args) {
  logLine(LogLevel::Info, fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace lenslet::firmware

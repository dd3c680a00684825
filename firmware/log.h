#pragma once
// The service's log: hal/log.h's logger under the category "lensletd",
// whose lines carry no label of their own ("<4>camera: ..." where the
// message names its part). Per-frame problems are never logged one by one:
// they become counters that the service reports periodically (see
// service.cpp).

#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "hal/log.h"

namespace lenslet::firmware {

using hal::LogLevel;

LENSLET_LOG_DECLARE_CATEGORY(Service)

// Writes one line; thread-safe.
inline void logLine(LogLevel level, std::string_view message) {
  hal::logMessage(logService(), level, message);
}

template <typename... Args>
void logError(fmt::format_string<Args...> format, Args&&... args) {
  hal::log(logService(), LogLevel::Error, format, std::forward<Args>(args)...);
}
template <typename... Args>
void logWarning(fmt::format_string<Args...> format, Args&&... args) {
  hal::log(logService(), LogLevel::Warning, format, std::forward<Args>(args)...);
}
template <typename... Args>
void logNotice(fmt::format_string<Args...> format, Args&&... args) {
  hal::log(logService(), LogLevel::Notice, format, std::forward<Args>(args)...);
}
template <typename... Args>
void logInfo(fmt::format_string<Args...> format, Args&&... args) {
  hal::log(logService(), LogLevel::Info, format, std::forward<Args>(args)...);
}

}  // namespace lenslet::firmware

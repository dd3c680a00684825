#pragma once
// One logger for everything below the service and for the service itself.
// Each subsystem logs through a named category (kms, gpio, v4l2, lensletd);
// each category has a threshold, so that one subsystem can be made verbose
// at start without the rest; every line goes to one sink, which a test can
// replace to see what was logged. The default sink writes one line per
// message on stderr, prefixed with the syslog level in angle brackets
// ("<4>kms: ...") so that journald files it at its level.
//
// Library code logs what it cannot return (a refused option it works
// around, a device that came back). Per-frame problems are never logged one
// by one: they become counters that the service reports periodically.

#include <atomic>
#include <functional>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "pipeline/core/result.h"

namespace lenslet::hal {

// The syslog levels; a lower number is more severe.
enum class LogLevel { Error = 3, Warning = 4, Notice = 5, Info = 6, Debug = 7 };

// "error", "warning", "notice", "info", "debug".
const char* logLevelName(LogLevel level);

// A named category with a threshold: messages less severe than the
// threshold are dropped before they are formatted. Define one per subsystem
// with LENSLET_LOG_DEFINE_CATEGORY; categories live for the whole program.
class LogCategory {
 public:
  // name: what thresholds refer to; label: what the journal line starts with
  // ("<4>label: ..."), the name unless given; empty for none.
  explicit LogCategory(std::string name);
  LogCategory(std::string name, std::string label);
  ~LogCategory();
  LogCategory(const LogCategory&) = delete;
  LogCategory& operator=(const LogCategory&) = delete;

  const std::string& name() const { return name_; }
  const std::string& label() const { return label_; }
  LogLevel threshold() const { return threshold_.load(std::memory_order_relaxed); }
  void setThreshold(LogLevel level) { threshold_.store(level, std::memory_order_relaxed); }
  bool enabled(LogLevel level) const {
    return static_cast<int>(level) <= static_cast<int>(threshold());
  }

 private:
  std::string name_;
  std::string label_;
  std::atomic<LogLevel> threshold_;
};

// The categories' default threshold: everything but debug.
constexpr LogLevel kDefaultLogThreshold = LogLevel::Info;

struct LogRecord {
  const LogCategory& category;
  LogLevel level;
  std::string_view message;
};

// "<N>label: message" (or "<N>message" for a category without a label),
// without the newline: what the default sink writes.
std::string journalLine(const LogRecord& record);

// Receives every message that passes its category's threshold. Calls are
// serialised (never two at once); a sink must not log itself.
using LogSink = std::function<void(const LogRecord&)>;

// Replaces the sink and returns the previous one; an empty sink restores the
// default (stderr, one write(2) per line).
LogSink setLogSink(LogSink sink);

// Sets thresholds from "name:level,name:level" ("*" names every category),
// e.g. "kms:debug,gpio:warning" or "*:warning,v4l2:debug"; later entries win.
// Applies to the categories that exist and to those defined later. An
// unknown level is a configuration Error naming the entry; the thresholds
// are unchanged then.
Status setLogThresholds(std::string_view spec);

// Forgets the thresholds set: every category at kDefaultLogThreshold.
void resetLogThresholds();

// Runs on: any thread.
void logMessage(const LogCategory& category, LogLevel level, std::string_view message);

template <typename... Args>
void log(const LogCategory& category, LogLevel level, fmt::format_string<Args...> format,
         Args&&... args) {
  if (category.enabled(level)) {
    logMessage(category, level, fmt::format(format, std::forward<Args>(args)...));
  }
}

}  // namespace lenslet::hal

// LENSLET_LOG_DECLARE_CATEGORY(Kms) in a header and
// LENSLET_LOG_DEFINE_CATEGORY(Kms, "kms") in one source file give a function
// logKms() returning the category, made on first use (so that no static
// initialisation order matters). Use them at namespace scope.
#define LENSLET_LOG_DECLARE_CATEGORY(ident) ::lenslet::hal::LogCategory& log##ident();
#define LENSLET_LOG_DEFINE_CATEGORY(ident, ...)               \
  ::lenslet::hal::LogCategory& log##ident() {                 \
    static ::lenslet::hal::LogCategory category{__VA_ARGS__}; \
    return category;                                          \
  }

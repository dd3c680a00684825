#include "hal/log.h"

#include <mutex>
#include <optional>
#include <vector>

#include <unistd.h>

namespace lenslet::hal {

namespace {

// The categories and the thresholds set so far, so that a category made
// after setLogThresholds still gets its level.
struct Registry {
  std::mutex mutex;
  std::vector<LogCategory*> categories;
  std::vector<std::pair<std::string, LogLevel>> thresholds;  // in the order given
  LogSink sink;
};

Registry& registry() {
  static Registry* r = new Registry;  // never destroyed: logging may outlive statics
  return *r;
}

LogLevel thresholdFor(const std::vector<std::pair<std::string, LogLevel>>& thresholds,
                      const std::string& name) {
  LogLevel level = kDefaultLogThreshold;
  for (const auto& [pattern, l] : thresholds) {
    if (pattern == "*" || pattern == name) {
      level = l;
    }
  }
  return level;
}

void writeToStderr(const LogRecord& record) {
  std::string line = journalLine(record);
  line.push_back('\n');
  // One write per line, so lines from several threads never interleave.
  const char* data = line.data();
  size_t left = line.size();
  while (left > 0) {
    const ssize_t n = ::write(STDERR_FILENO, data, left);
    if (n <= 0) {
      return;  // stderr gone: nothing better to do with a log line
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
}

std::optional<LogLevel> parseLevel(std::string_view text) {
  for (LogLevel l :
       {LogLevel::Error, LogLevel::Warning, LogLevel::Notice, LogLevel::Info, LogLevel::Debug}) {
    if (text == logLevelName(l)) {
      return l;
    }
  }
  return std::nullopt;
}

}  // namespace

const char* logLevelName(LogLevel level) {
  switch (level) {
    case LogLevel::Error:
      return "error";
    case LogLevel::Warning:
      return "warning";
    case LogLevel::Notice:
      return "notice";
    case LogLevel::Info:
      return "info";
    case LogLevel::Debug:
      return "debug";
  }
  return "unknown";
}

LogCategory::LogCategory(std::string name) : LogCategory(name, name) {}

LogCategory::LogCategory(std::string name, std::string label)
    : name_(std::move(name)), label_(std::move(label)), threshold_(kDefaultLogThreshold) {
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  threshold_.store(thresholdFor(r.thresholds, name_), std::memory_order_relaxed);
  r.categories.push_back(this);
}

LogCategory::~LogCategory() {
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  std::erase(r.categories, this);
}

std::string journalLine(const LogRecord& record) {
  std::string line;
  line.reserve(record.message.size() + record.category.label().size() + 5);
  line.push_back('<');
  line.push_back(static_cast<char>('0' + static_cast<int>(record.level)));
  line.push_back('>');
  if (!record.category.label().empty()) {
    line.append(record.category.label());
    line.append(": ");
  }
  line.append(record.message);
  return line;
}

LogSink setLogSink(LogSink sink) {
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  std::swap(r.sink, sink);
  return sink;
}

Status setLogThresholds(std::string_view spec) {
  std::vector<std::pair<std::string, LogLevel>> parsed;
  size_t at = 0;
  while (at <= spec.size()) {
    size_t end = spec.find(',', at);
    if (end == std::string_view::npos) {
      end = spec.size();
    }
    const std::string_view entry = spec.substr(at, end - at);
    at = end + 1;
    if (entry.empty()) {
      continue;
    }
    const size_t colon = entry.find(':');
    const std::optional<LogLevel> level =
        colon == std::string_view::npos ? std::nullopt : parseLevel(entry.substr(colon + 1));
    if (colon == 0 || !level) {
      return Error::configuration(
          fmt::format("log thresholds: '{}' is not NAME:LEVEL with LEVEL one of error, warning, "
                      "notice, info, debug",
                      entry));
    }
    parsed.emplace_back(std::string(entry.substr(0, colon)), *level);
  }
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  r.thresholds.insert(r.thresholds.end(), parsed.begin(), parsed.end());
  for (LogCategory* c : r.categories) {
    c->setThreshold(thresholdFor(r.thresholds, c->name()));
  }
  return Ok{};
}

void resetLogThresholds() {
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  r.thresholds.clear();
  for (LogCategory* c : r.categories) {
    c->setThreshold(kDefaultLogThreshold);
  }
}

void logMessage(const LogCategory& category, LogLevel level, std::string_view message) {
  if (!category.enabled(level)) {
    return;
  }
  const LogRecord record{category, level, message};
  Registry& r = registry();
  const std::lock_guard lock(r.mutex);
  if (r.sink) {
    r.sink(record);
  } else {
    writeToStderr(record);
  }
}

}  // namespace lenslet::hal

#include "tests/support/log_capture.h"

#include <utility>

namespace lenslet::testing {

LogCapture::LogCapture() {
  previous_ = hal::setLogSink([this](const hal::LogRecord& r) {
    records_.push_back(
        CapturedLog{r.category.name(), r.level, std::string(r.message), hal::journalLine(r)});
  });
}

LogCapture::~LogCapture() {
  hal::setLogSink(std::move(previous_));
  hal::resetLogThresholds();
}

std::vector<std::string> LogCapture::messages(std::string_view category) const {
  std::vector<std::string> out;
  for (const CapturedLog& r : records_) {
    if (r.category == category) {
      out.push_back(r.message);
    }
  }
  return out;
}

std::vector<std::string> LogCapture::lines(std::string_view category) const {
  std::vector<std::string> out;
  for (const CapturedLog& r : records_) {
    if (r.category == category) {
      out.push_back(r.line);
    }
  }
  return out;
}

}  // namespace lenslet::testing

#pragma once
// Catches what is logged (hal/log.h) while it lives, instead of stderr, and
// puts the previous sink and the default thresholds back when it goes.

#include <string>
#include <string_view>
#include <vector>

#include "hal/log.h"

namespace lenslet::testing {

struct CapturedLog {
  std::string category;  // its name
  hal::LogLevel level;
  std::string message;
  std::string line;  // as the journal would get it: "<4>kms: ..."
};

class LogCapture {
 public:
  LogCapture();
  ~LogCapture();
  LogCapture(const LogCapture&) = delete;
  LogCapture& operator=(const LogCapture&) = delete;

  const std::vector<CapturedLog>& records() const { return records_; }
  // The messages of one category, in order.
  std::vector<std::string> messages(std::string_view category) const;
  // The journal lines of one category, in order.
  std::vector<std::string> lines(std::string_view category) const;
  void clear() { records_.clear(); }

 private:
  std::vector<CapturedLog> records_;
  hal::LogSink previous_;
};

}  // namespace lenslet::testing

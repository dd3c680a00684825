#include "firmware/log.h"

#include <string>

#include <unistd.h>

namespace lenslet::firmware {

void logLine(LogLevel level, std::string_view message) {
  std::string line;
  line.reserve(message.size() + 4);
  line.push_back('<');
  line.push_back(static_cast<char>('0' + static_cast<int>(level)));
  line.push_back('>');
  line.append(message);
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

}  // namespace lenslet::firmware

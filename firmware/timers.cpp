#include "firmware/timers.h"

#include <stdexcept>
#include <string>
#include <utility>

namespace lenslet::firmware {

std::unique_ptr<hal::Timer> makeTimer(hal::Clock& clock, const char* what) {
  auto timer = clock.createTimer();
  if (!timer) {
    throw std::runtime_error(std::string(what) + " timer: " + timer.error().message);
  }
  return std::move(*timer);
}

}  // namespace lenslet::firmware

#include "firmware/notifier.h"

#include <string>

#include <systemd/sd-daemon.h>

#include "firmware/log.h"

namespace lenslet::firmware {

SystemdNotifier::SystemdNotifier() {
  uint64_t usec = 0;
  const int r = sd_watchdog_enabled(0, &usec);
  if (r > 0 && usec > 0) {
    watchdog_ns_ = static_cast<int64_t>(usec) * 1000;
  } else if (r < 0) {
    logWarning("systemd: watchdog settings unreadable (WATCHDOG_USEC): error {}", -r);
  }
}

void SystemdNotifier::notify(std::string_view state) {
  const std::string text(state);
  const int r = sd_notify(0, text.c_str());
  if (r < 0) {
    // Only when NOTIFY_SOCKET is set and unusable; once is enough.
    static bool warned = false;
    if (!warned) {
      warned = true;
      logWarning("systemd: sd_notify failed (error {}); health reports are lost", -r);
    }
  }
}

}  // namespace lenslet::firmware

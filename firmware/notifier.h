#pragma once
// Health reports to the service manager (sd_notify(3)): READY, RELOADING,
// STOPPING, STATUS and WATCHDOG. The service's HealthMonitor decides when to
// send what (see health_monitor.h); this only delivers. Tests substitute a recording notifier.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace lenslet::firmware {

class Notifier {
 public:
  virtual ~Notifier() = default;

  // One sd_notify state string, e.g. "READY=1\nSTATUS=running".
  virtual void notify(std::string_view state) = 0;

  // The watchdog interval the manager expects pings within (WatchdogSec=);
  // nullopt when no watchdog is configured.
  virtual std::optional<int64_t> watchdogIntervalNs() const = 0;
};

// libsystemd's sd_notify; does nothing outside systemd (no NOTIFY_SOCKET).
class SystemdNotifier final : public Notifier {
 public:
  SystemdNotifier();
  void notify(std::string_view state) override;
  std::optional<int64_t> watchdogIntervalNs() const override { return watchdog_ns_; }

 private:
  std::optional<int64_t> watchdog_ns_;
};

}  // namespace lenslet::firmware

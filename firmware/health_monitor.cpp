#include "firmware/health_monitor.h"

#include <fmt/format.h>

#include "firmware/log.h"
#include "firmware/timers.h"
#include "firmware/unit_controls.h"

namespace lenslet::firmware {
namespace {

constexpr int64_t kStartTimeoutExtendNs = 10 * hal::kNsPerSecond;
constexpr int64_t kCountersLogNs = 60 * hal::kNsPerSecond;

std::string formatMs(int64_t ns) {
  return fmt::format("{:.0f} ms", static_cast<double>(ns) / hal::kNsPerMs);
}

}  // namespace

bool alive(const Liveness& state, int64_t now_ns, int64_t frame_age_limit_ns) {
  if (state.camera_state == hal::CameraState::Stalled) {
    return false;  // a hung camera: let systemd restart us
  }
  if (state.render_started_ns >= 0 && now_ns - state.render_started_ns > frame_age_limit_ns) {
    return false;  // a hung renderer
  }
  if (state.flip_pending && state.last_flip_ns > 0 &&
      now_ns - state.last_flip_ns > frame_age_limit_ns) {
    return false;  // flips stopped completing
  }
  // Frames arrive, or the service is deliberately waiting (a camera being
  // retried, a frozen picture).
  return state.camera_state == hal::CameraState::Disconnected || state.frozen ||
         now_ns - state.last_camera_frame_ns <= frame_age_limit_ns;
}

std::string statusNotification(const StatusSnapshot& snapshot, bool ready_sent) {
  std::string line = "STATUS=" + snapshot.preset_name + " " +
                     formatDepth(snapshot.preset_depth_mm) + ", " + methodName(snapshot.method) +
                     fmt::format(", {:.1f} fps, camera ", snapshot.fps) +
                     hal::toString(snapshot.camera_state);
  if (!snapshot.display_fault.empty()) {
    line += ", " + snapshot.display_fault;
  }
  if (!ready_sent) {
    // Still waiting for the camera: keep systemd from timing the start out
    // while the panel says what is missing.
    line += fmt::format("\nEXTEND_TIMEOUT_USEC={}", kStartTimeoutExtendNs / 1000 * 2);
  }
  return line;
}

std::string countersLine(const hal::CameraStats& camera, uint64_t frozen_skipped,
                         const RenderWorkerStats& render, const hal::DisplayStats& display,
                         std::string_view backend) {
  std::string line = fmt::format(
      "counters: camera {} received, {} dropped (consumer slow), {} missing in {} gaps, {} "
      "stalls, {} disconnects, {} held back while frozen; render {} done, {} replaced, {} "
      "failed; display {} flips, {} replaced, {} commit failures",
      camera.received, camera.dropped_in_mailbox, camera.frames_missing, camera.sequence_gaps,
      camera.stalls, camera.disconnects, frozen_skipped, render.rendered, render.replaced,
      render.failed, display.flips, display.replaced, display.commit_failures);
  if (!backend.empty()) {
    line += "; ";
    line += backend;
  }
  return line;
}

HealthMonitor::HealthMonitor(hal::Clock& clock, Notifier& notifier, const ServiceSpec& spec)
    : clock_(clock), notifier_(notifier), watchdog_timer_(makeTimer(clock, "watchdog")) {
  reconfigure(spec);
}

void HealthMonitor::reconfigure(const ServiceSpec& spec) {
  frame_age_limit_ns_ = int64_t{spec.watchdog_frame_age_ms} * hal::kNsPerMs;
}

void HealthMonitor::starting() {
  notifier_.notify("STATUS=starting");
}

void HealthMonitor::displayFailed(const std::string& why) {
  notifier_.notify("STATUS=display failed: " + why);
}

void HealthMonitor::reloading() {
  notifier_.notify("RELOADING=1");
}

void HealthMonitor::reloaded() {
  notifier_.notify("READY=1");
}

void HealthMonitor::stopping() {
  notifier_.notify("STOPPING=1");
}

void HealthMonitor::sendReadyIfUp(bool display_up, bool camera_streamed,
                                  const StatusSnapshot& state) {
  if (ready_sent_ || !display_up || !camera_streamed) {
    return;
  }
  ready_sent_ = true;
  logInfo("ready: preset {} ({}), {}", state.preset_name, formatDepth(state.preset_depth_mm),
          methodName(state.method));
  notifier_.notify("READY=1\nSTATUS=running");
}

void HealthMonitor::startWatchdog() {
  if (const auto interval = notifier_.watchdogIntervalNs()) {
    watchdog_timer_->arm(clock_.nowNs() + *interval / 2);
    logInfo("systemd watchdog: every {}; pings only while frames are produced",
            formatMs(*interval));
  }
}

void HealthMonitor::onWatchdogTimer(const Liveness& state) {
  if (!watchdog_timer_->consume()) {
    return;
  }
  const auto interval = notifier_.watchdogIntervalNs();
  if (!interval) {
    return;
  }
  watchdog_timer_->arm(clock_.nowNs() + *interval / 2);
  if (ready_sent_ && alive(state, clock_.nowNs(), frame_age_limit_ns_)) {
    notifier_.notify("WATCHDOG=1");
    ++watchdog_pings_;
  }
}

void HealthMonitor::measureFrameRate(uint64_t presented) {
  const int64_t now = clock_.nowNs();
  if (last_status_ns_ >= 0 && now > last_status_ns_) {
    fps_ = static_cast<double>(presented - presented_at_last_status_) * hal::kNsPerSecond /
           static_cast<double>(now - last_status_ns_);
  }
  last_status_ns_ = now;
  presented_at_last_status_ = presented;
}

void HealthMonitor::sendStatus(const StatusSnapshot& state) {
  notifier_.notify(statusNotification(state, ready_sent_));
}

bool HealthMonitor::countersDue() {
  const int64_t now = clock_.nowNs();
  if (now - last_counters_log_ns_ < kCountersLogNs) {
    return false;
  }
  last_counters_log_ns_ = now;
  return true;
}

void HealthMonitor::logCounters(std::string line, bool always) {
  if (always || line != last_counters_) {
    logInfo("{}", line);
    last_counters_ = std::move(line);
  }
}

}  // namespace lenslet::firmware

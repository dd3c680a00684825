#pragma once
// The service's health as the service manager sees it (sd_notify(3)):
//  - READY=1 once, when the display is modeset and the camera has streamed;
//    until then STATUS= carries EXTEND_TIMEOUT_USEC so that systemd keeps
//    waiting while the panel says what is missing;
//  - STATUS= with the preset, the frame rate and the camera's state;
//  - WATCHDOG=1 at half the manager's interval, but only while alive()
//    holds, so that a hung service is restarted;
//  - RELOADING=1 ... READY=1 around a reload, STOPPING=1 on every exit path;
//  - the counters in the log, at most once a minute and only when changed.
//
// Threads: the event loop only.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "config/unit_config.h"
#include "firmware/notifier.h"
#include "firmware/render_worker.h"
#include "firmware/status_text.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/display.h"

namespace lenslet::firmware {

// What the watchdog policy looks at, at one moment.
struct Liveness {
  hal::CameraState camera_state = hal::CameraState::Stopped;
  bool frozen = false;               // the picture is held on purpose
  int64_t last_camera_frame_ns = 0;  // the newest frame, or the camera's latest (re)start
  int64_t render_started_ns = -1;    // when the render in progress began; -1: idle
  bool flip_pending = false;         // a flip was committed and has not completed
  int64_t last_flip_ns = 0;          // the latest completed flip; 0: none yet
};

// The watchdog policy: frames are being produced. False for a stalled
// camera (streaming but silent), a render running longer than the limit,
// and a pending flip while the last completed one is older than the limit;
// otherwise true if a camera frame came within the limit, or the service
// waits on purpose (a disconnected camera being retried, a frozen picture).
bool alive(const Liveness& state, int64_t now_ns, int64_t frame_age_limit_ns);

// sd_notify's STATUS= for `snapshot`: "STATUS=<preset> <depth>, <method>,
// <fps> fps, camera <state>[, <display fault>]", and while READY=1 is not
// sent yet an EXTEND_TIMEOUT_USEC= line.
std::string statusNotification(const StatusSnapshot& snapshot, bool ready_sent);

// The counters line of the log. `backend` is the camera backend's own
// counters (DepthCamera::backendCounters()), appended when not empty.
std::string countersLine(const hal::CameraStats& camera, uint64_t frozen_skipped,
                         const RenderWorkerStats& render, const hal::DisplayStats& display,
                         std::string_view backend = {});

class HealthMonitor {
 public:
  // Throws std::runtime_error if the watchdog timer cannot be made.
  HealthMonitor(hal::Clock& clock, Notifier& notifier, const ServiceSpec& spec);

  // The frame-age limit of a new configuration (SIGHUP).
  void reconfigure(const ServiceSpec& spec);

  void starting();                             // STATUS=starting
  void displayFailed(const std::string& why);  // STATUS=display failed: <why>
  void reloading();                            // RELOADING=1
  void reloaded();                             // READY=1, after a reload applied or refused
  void stopping();                             // STOPPING=1

  // READY=1, the first time the display is up and the camera has streamed;
  // `state` names the preset in the log.
  void sendReadyIfUp(bool display_up, bool camera_streamed, const StatusSnapshot& state);
  bool readySent() const { return ready_sent_; }

  // Arms the watchdog timer if the manager expects pings.
  void startWatchdog();
  int watchdogFd() const { return watchdog_timer_->fd(); }
  // The watchdog timer's fd was readable: re-arms it, and pings if READY=1
  // was sent and the service is alive() in `state`.
  void onWatchdogTimer(const Liveness& state);
  uint64_t watchdogPings() const { return watchdog_pings_; }

  // At each status refresh: the frame rate since the previous one, from the
  // count of presented frames.
  void measureFrameRate(uint64_t presented);
  double fps() const { return fps_; }

  // STATUS= (statusNotification()).
  void sendStatus(const StatusSnapshot& state);

  // True (and restarts the minute) once a minute has passed since the
  // counters were last due.
  bool countersDue();
  // Logs `line` unless it is the line logged last; `always` logs it anyway
  // (at exit).
  void logCounters(std::string line, bool always = false);

 private:
  hal::Clock& clock_;
  Notifier& notifier_;
  std::unique_ptr<hal::Timer> watchdog_timer_;
  int64_t frame_age_limit_ns_ = 0;
  bool ready_sent_ = false;
  uint64_t watchdog_pings_ = 0;
  double fps_ = 0;
  uint64_t presented_at_last_status_ = 0;
  int64_t last_status_ns_ = -1;  // -1: no status refresh yet
  int64_t last_counters_log_ns_ = 0;
  std::string last_counters_;
};

}  // namespace lenslet::firmware

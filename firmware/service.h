#pragma once
// lensletd's service: one event loop on the calling thread that owns the
// devices (camera, display, buttons, signals, timers) and hands frames to
// the render worker. What it promises (the contract):
//  - Newest frame wins at every hand-off (camera mailbox, render worker,
//    display flip queue); latency never queues.
//  - Health: READY=1 only once the display is modeset and the camera
//    streams (until then EXTEND_TIMEOUT_USEC keeps systemd waiting and the
//    panel says what is missing); STATUS= with the frame rate; WATCHDOG=1
//    only while frames are produced (alive()); STOPPING=1 on every exit
//    path; SIGHUP reloads with RELOADING=1 ... READY=1, and a bad new file
//    is refused with the old one kept.
//  - Faults: a camera that stalls or disappears keeps the last frame on the
//    panel and says so in the status panel; a disconnected camera is
//    restarted with backoff; a display that is unplugged is re-modeset when
//    it comes back (Display::checkLink).
//  - Simulated time: on a SimulatedClock the loop runs in lockstep (it
//    advances the clock only when nothing is ready and the render worker is
//    idle), so a simulated run is deterministic and as fast as the machine.
//
// Each job has a room of its own, testable alone: CameraSupervisor (the
// camera's state and restarts with backoff), PanelPresenter (the panel, the
// frames in flight, flips, dumps), HealthMonitor (READY, STATUS, the
// watchdog policy, counters) and statusText() (what the status panel says).
// The loop here ties them together with the render worker, the buttons
// (UnitControls), signals and reload.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "config/unit_config.h"
#include "firmware/camera_supervisor.h"
#include "firmware/exit_codes.h"
#include "firmware/health_monitor.h"
#include "firmware/notifier.h"
#include "firmware/panel_presenter.h"
#include "firmware/render_worker.h"
#include "firmware/signal_source.h"
#include "firmware/status_panel.h"
#include "firmware/status_text.h"
#include "firmware/unit_controls.h"
#include "hal/buttons.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/display.h"

namespace lenslet::firmware {

struct ServiceOptions {
  std::optional<uint64_t> max_frames;  // stop (exit 0) after this many presented frames
  std::filesystem::path dump_dir;      // write panel-/eia-<frame>.png here
  int dump_every = 0;                  // every K-th presented frame; 0 = never
  // SIGHUP: loads the configuration anew; empty = reload refused.
  std::function<Result<UnitConfig>()> reload;
  // false: on_presented sees no panel (PresentedFrame::panel empty), so
  // presenting copies no panel for it (a benchmark that only counts frames).
  bool observer_sees_panels = true;
};

class Service {
 public:
  // The devices are created, not started. `signals` may be null (tests).
  Service(UnitConfig config, hal::Clock& clock, std::unique_ptr<hal::DepthCamera> camera,
          std::unique_ptr<hal::Display> display, std::unique_ptr<hal::ButtonInput> buttons,
          Notifier& notifier, SignalSource* signals, ServiceOptions options);
  ~Service();

  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Runs until SIGTERM/SIGINT, max_frames, or a fatal device error; returns
  // the exit code. On a SimulatedClock the loop drives the clock.
  int run();

  // Observers, called on the loop thread.
  std::function<void(const PresentedFrame&)> on_presented;
  // Each EIA taken from the render worker, before it is presented.
  std::function<void(const RenderedEia&)> on_rendered;
  std::function<void(const hal::ButtonEvent&)> on_button;

  // Asks the loop to stop after the current iteration (from the loop thread,
  // e.g. inside an observer).
  void requestStop() { stop_requested_ = true; }

  const StatusLines& statusLines() const { return status_; }
  const UnitControls& controls() const { return controls_; }
  uint64_t presentedFrames() const { return presenter_.presented(); }
  uint64_t watchdogPings() const { return health_.watchdogPings(); }
  hal::CameraState cameraState() const { return camera_supervisor_.state(); }

 private:
  int startUp();
  int loop();
  void shutDown();

  void startButtons();
  // After the supervisor (re)started the camera: an error it does not retry
  // stops the service with that error's exit code (false).
  bool cameraGoesOn(const Status& started);

  void onCamera();
  void onRendered();
  void onFlips();
  void onButtons();
  void onSignal();
  void onStatusTimer();
  void onWatchdogTimer();
  void onRetryTimer();
  void onLinkTimer();

  void submitRender();
  void present(bool new_eia);
  // Acts on what the display link check found (a fault shown, a panel back).
  void checkDisplayLink();
  StatusSnapshot snapshot() const;
  Liveness liveness() const;
  void updateStatus();
  void reload();
  std::string counters() const;

  UnitConfig config_;
  hal::Clock& clock_;
  hal::SimulatedClock* sim_clock_;  // non-null: lockstep
  std::unique_ptr<hal::DepthCamera> camera_;
  std::unique_ptr<hal::Display> display_;
  std::unique_ptr<hal::ButtonInput> buttons_;
  SignalSource* signals_;
  ServiceOptions options_;

  // The rooms; they hold references to the devices above.
  CameraSupervisor camera_supervisor_;
  PanelPresenter presenter_;
  HealthMonitor health_;
  UnitControls controls_;
  std::unique_ptr<RenderWorker> worker_;
  std::unique_ptr<hal::Timer> status_timer_;

  std::optional<RgbdFrame> last_frame_;  // re-rendered on a preset change while frozen or stalled
  uint64_t next_job_ = 0;
  int64_t render_started_ns_ = -1;  // -1: idle
  std::string render_fault_;
  std::string buttons_fault_;
  StatusLines status_;
  uint64_t frozen_skipped_ = 0;
  bool stop_requested_ = false;
  int exit_code_ = kExitOk;
};

}  // namespace lenslet::firmware

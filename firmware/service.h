#pragma once
// lensletd's service: one event loop on the calling thread that owns the
// devices (camera, display, buttons, signals, timers) and hands frames to
// the render worker. What it promises (the contract):
//  - Newest frame wins at every hand-off (camera mailbox, render worker,
//    display flip queue); latency never queues.
//  - Health: READY=1 only once the display is modeset and the camera
//    streams (until then EXTEND_TIMEOUT_USEC keeps systemd waiting and the
//    panel says what is missing); STATUS= with the frame rate; WATCHDOG=1
//    only while frames are produced (see alive()); STOPPING=1 on every exit
//    path; SIGHUP reloads with RELOADING=1 ... READY=1, and a bad new file
//    is refused with the old one kept.
//  - Faults: a camera that stalls or disappears keeps the last frame on the
//    panel and says so in the status panel; a disconnected camera is
//    restarted with backoff; a display that is unplugged is re-modeset when
//    it comes back (Display::checkLink).
//  - Simulated time: on a SimulatedClock the loop runs in lockstep (it
//    advances the clock only when nothing is ready and the render worker is
//    idle), so a simulated run is deterministic and as fast as the machine.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "config/unit_config.h"
#include "firmware/exit_codes.h"
#include "firmware/notifier.h"
#include "firmware/render_worker.h"
#include "firmware/signal_source.h"
#include "firmware/status_panel.h"
#include "firmware/text_renderer.h"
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
};

// One presented frame, for observers (tests) and the dump.
// Counted are the flips that show a newly rendered EIA; the status panel's
// own refreshes (once a status interval) are flips too but not frames.
struct PresentedFrame {
  bool new_eia = true;  // false: a status refresh (observers only; never dumped or counted)
  uint64_t number = 0;  // 1-based count of presented frames (the last one, for a refresh)
  int64_t timestamp_ns = 0;
  const cv::Mat* panel = nullptr;  // the whole panel as shown
  cv::Rect eia_rect;               // where the lens array's EIA sits on it
  std::string preset_name;
  double depth_mm = 0;  // the preset the EIA was rendered at
  ModelMethod method = ModelMethod::Polygon;
  StatusLines status;  // what the status panel showed
};

struct HealthReport {
  int64_t timestamp_ns = 0;
  std::string state;  // the sd_notify string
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
  std::function<void(const hal::ButtonEvent&)> on_button;

  // Asks the loop to stop after the current iteration (from the loop thread,
  // e.g. inside an observer).
  void requestStop() { stop_requested_ = true; }

  const StatusLines& statusLines() const { return status_; }
  const UnitControls& controls() const { return controls_; }
  uint64_t presentedFrames() const { return presented_; }
  uint64_t watchdogPings() const { return watchdog_pings_; }
  hal::CameraState cameraState() const { return camera_state_; }

 private:
  struct PanelRecord {
    cv::Mat panel;  // a copy, kept only while someone wants it (dump, observer)
    std::string preset_name;
    double depth_mm = 0;
    ModelMethod method = ModelMethod::Polygon;
    StatusLines status;
    bool new_eia = false;  // false: a status refresh of the same picture
  };

  int startUp();
  int loop();
  void shutDown();

  Status setUpDisplay();
  // Fills the panel with the background (if `clear`) and places the status
  // panel beside the EIA rectangle.
  void layOutPanel(bool clear);
  void startButtons();
  void tryStartCamera();
  void armCameraRetry(const std::string& why);

  void onCamera();
  void onCameraState(const hal::CameraStateChange& change);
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
  void updateStatus();
  bool alive() const;
  void sendReadyIfUp();
  void reload();
  void dumpFrame(const PresentedFrame& frame);
  void logCounters();
  std::unique_ptr<hal::Timer> makeTimer(const char* what);

  UnitConfig config_;
  hal::Clock& clock_;
  hal::SimulatedClock* sim_clock_;  // non-null: lockstep
  std::unique_ptr<hal::DepthCamera> camera_;
  std::unique_ptr<hal::Display> display_;
  std::unique_ptr<hal::ButtonInput> buttons_;
  Notifier& notifier_;
  SignalSource* signals_;
  ServiceOptions options_;

  std::unique_ptr<RenderWorker> worker_;
  TextRenderer text_;
  StatusPanel status_panel_;
  UnitControls controls_;

  std::unique_ptr<hal::Timer> status_timer_;
  std::unique_ptr<hal::Timer> watchdog_timer_;
  std::unique_ptr<hal::Timer> retry_timer_;
  std::unique_ptr<hal::Timer> link_timer_;

  cv::Mat panel_;  // composed here, copied by present()
  cv::Rect eia_rect_;
  std::optional<cv::Rect> status_rect_;
  cv::Mat eia_;  // the newest EIA rendered
  std::string eia_preset_name_;
  double eia_depth_mm_ = 0;
  ModelMethod eia_method_ = ModelMethod::Polygon;
  std::optional<RgbdFrame> last_frame_;  // re-rendered on a preset change while frozen or stalled
  uint64_t next_job_ = 0;
  uint64_t next_sequence_ = 0;
  std::map<uint64_t, PanelRecord> in_flight_;  // by display sequence

  bool display_up_ = false;
  bool camera_streamed_ = false;
  bool ready_sent_ = false;
  bool stop_requested_ = false;
  int exit_code_ = kExitOk;
  hal::CameraState camera_state_ = hal::CameraState::Stopped;
  std::string camera_reason_;
  int64_t retry_delay_ns_ = 0;
  int64_t retry_at_ns_ = 0;
  int64_t started_ns_ = 0;
  int64_t last_camera_frame_ns_ = 0;
  int64_t last_flip_ns_ = 0;
  int64_t render_started_ns_ = -1;  // -1: idle
  std::string display_fault_;
  std::string render_fault_;
  std::string buttons_fault_;
  double fps_ = 0;
  uint64_t flips_at_last_status_ = 0;
  int64_t last_status_ns_ = -1;  // -1: no status refresh yet
  int64_t last_counters_log_ns_ = 0;
  std::string last_counters_;
  StatusLines status_;
  uint64_t presented_ = 0;  // flips that showed a newly rendered EIA
  uint64_t watchdog_pings_ = 0;
  uint64_t frozen_skipped_ = 0;
};

}  // namespace lenslet::firmware

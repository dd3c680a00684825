#include "firmware/service.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <poll.h>

#include "firmware/log.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/optics/display_geometry.h"

namespace lenslet::firmware {
namespace {

constexpr int64_t kLinkCheckNs = hal::kNsPerSecond;
constexpr int64_t kStartTimeoutExtendNs = 10 * hal::kNsPerSecond;
constexpr int64_t kCountersLogNs = 60 * hal::kNsPerSecond;

std::string formatMs(int64_t ns) {
  return fmt::format("{:.0f} ms", static_cast<double>(ns) / hal::kNsPerMs);
}

std::string formatDepth(double mm) {
  return fmt::format("{:g} mm", mm);
}

cv::Rect eiaRectOf(const UnitConfig& config) {
  const DisplayGeometry geometry(config.display);
  return {geometry.eiaOffsetX(), geometry.eiaOffsetY(), geometry.eiaWidth(), geometry.eiaHeight()};
}

}  // namespace

Service::Service(UnitConfig config, hal::Clock& clock, std::unique_ptr<hal::DepthCamera> camera,
                 std::unique_ptr<hal::Display> display, std::unique_ptr<hal::ButtonInput> buttons,
                 Notifier& notifier, SignalSource* signals, ServiceOptions options)
    : config_(std::move(config)),
      clock_(clock),
      sim_clock_(dynamic_cast<hal::SimulatedClock*>(&clock)),
      camera_(std::move(camera)),
      display_(std::move(display)),
      buttons_(std::move(buttons)),
      notifier_(notifier),
      signals_(signals),
      options_(std::move(options)),
      status_panel_(text_),
      controls_(config_) {
  if (!camera_ || !display_) {
    throw std::invalid_argument("Service: a camera and a display are required");
  }
  if (!text_.problem().empty()) {
    logWarning("status panel: {}", text_.problem());
  }
  status_timer_ = makeTimer("status");
  watchdog_timer_ = makeTimer("watchdog");
  retry_timer_ = makeTimer("camera retry");
  link_timer_ = makeTimer("display link");
  eia_rect_ = eiaRectOf(config_);
}

Service::~Service() = default;

std::unique_ptr<hal::Timer> Service::makeTimer(const char* what) {
  auto timer = clock_.createTimer();
  if (!timer) {
    throw std::runtime_error(std::string(what) + " timer: " + timer.error().message);
  }
  return std::move(*timer);
}

int Service::run() {
  started_ns_ = clock_.nowNs();
  int code = startUp();
  if (code == kExitOk) {
    code = loop();
  }
  shutDown();
  return code;
}

// --- start-up and shut-down -------------------------------------------------

int Service::startUp() {
  notifier_.notify("STATUS=starting");
  if (Status s = setUpDisplay(); !s) {
    logError("display: {} ({} error)", s.error().message, errorKindName(s.error().kind));
    notifier_.notify("STATUS=display failed: " + s.error().message);
    return exitCodeFor(s.error().kind);
  }
  worker_ = std::make_unique<RenderWorker>(config_);
  startButtons();
  tryStartCamera();
  status_timer_->arm(clock_.nowNs());
  link_timer_->arm(clock_.nowNs() + kLinkCheckNs);
  if (const auto interval = notifier_.watchdogIntervalNs()) {
    watchdog_timer_->arm(clock_.nowNs() + *interval / 2);
    logInfo("systemd watchdog: every {}; pings only while frames are produced",
            formatMs(*interval));
  }
  updateStatus();
  present(false);  // the status panel, before the first camera frame
  return kExitOk;
}

Status Service::setUpDisplay() {
  const int width = config_.display.panel_width_px;
  const int height = config_.display.panel_height_px;
  const auto modes = display_->modes();
  std::string offered;
  const hal::DisplayMode* chosen = nullptr;
  for (const hal::DisplayMode& m : modes) {
    offered += (offered.empty() ? "" : ", ") + m.name + (m.preferred ? " (preferred)" : "");
    // The EIA is placed pixel for pixel, so the mode must be the panel's
    // configured resolution; among equal sizes the preferred (or first) one.
    if (m.width == width && m.height == height &&
        (!chosen || (m.preferred && !chosen->preferred))) {
      chosen = &m;
    }
  }
  logInfo("display: modes offered: {}", offered.empty() ? "none" : offered);
  if (!chosen) {
    return Error::configuration(fmt::format(
        "no mode of {}x{} (panel.width_px x panel.height_px in {}); the display offers: {}", width,
        height, config_.source.empty() ? "the built-in configuration" : config_.source,
        offered.empty() ? "none" : offered));
  }
  if (Status s = display_->setMode(*chosen); !s) {
    return s;
  }
  logInfo("display: {} set; EIA {}x{} at ({}, {})", chosen->name, eia_rect_.width, eia_rect_.height,
          eia_rect_.x, eia_rect_.y);
  panel_.create(height, width, CV_8UC3);
  layOutPanel(true);
  display_up_ = true;
  display_fault_.clear();
  return Ok{};
}

void Service::layOutPanel(bool clear) {
  if (clear) {
    const auto& bg = config_.render.background_rgb;
    panel_.setTo(cv::Scalar(bg[2], bg[1], bg[0]));
  }
  status_rect_.reset();
  if (config_.service.status_panel) {
    status_rect_ = statusArea(panel_.size(), eia_rect_);
    if (!status_rect_) {
      logWarning("status panel: no room beside the lens array on a {}x{} panel; not shown",
                 panel_.cols, panel_.rows);
    }
  }
}

void Service::startButtons() {
  if (!buttons_) {
    return;
  }
  if (Status s = buttons_->start(); !s) {
    buttons_fault_ = "buttons: " + s.error().message;
    logError("{}; running without buttons", buttons_fault_);
    return;
  }
  std::string names;
  for (const auto& n : buttons_->buttonNames()) {
    names += (names.empty() ? "" : ", ") + n;
  }
  logInfo("buttons: {}", names);
  if (Status s = buttons_->showActivePreset(controls_.presetIndex()); !s) {
    logWarning("buttons: preset LED: {}", s.error().message);
  }
}

void Service::tryStartCamera() {
  if (camera_->running()) {
    camera_->stop();
  }
  if (Status s = camera_->start(); !s) {
    camera_state_ = hal::CameraState::Disconnected;
    armCameraRetry(s.error().message);
    return;
  }
  camera_state_ = hal::CameraState::Starting;
  camera_reason_.clear();
  last_camera_frame_ns_ = clock_.nowNs();
}

void Service::armCameraRetry(const std::string& why) {
  const int64_t initial = int64_t{config_.service.camera_retry_initial_ms} * hal::kNsPerMs;
  const int64_t max = int64_t{config_.service.camera_retry_max_ms} * hal::kNsPerMs;
  retry_delay_ns_ = retry_delay_ns_ == 0 ? initial : std::min(max, retry_delay_ns_ * 2);
  retry_at_ns_ = clock_.nowNs() + retry_delay_ns_;
  retry_timer_->arm(retry_at_ns_);
  camera_reason_ = why;
  logWarning("camera: {}; retrying in {}", why, formatMs(retry_delay_ns_));
  updateStatus();
}

void Service::shutDown() {
  notifier_.notify("STOPPING=1");
  logInfo("stopping after {} presented frames", presented_);
  last_counters_.clear();  // the counters at exit, even if unchanged since the last line
  logCounters();
  worker_.reset();  // finishes the frame in progress
  if (camera_->running()) {
    camera_->stop();
  }
  if (buttons_ && buttons_->running()) {
    (void)buttons_->showActivePreset(std::nullopt);
    buttons_->stop();
  }
  // The display restores the console when it is destroyed (KMS: the saved
  // CRTC), which the owner does after run() returns.
}

// --- the loop ---------------------------------------------------------------

int Service::loop() {
  struct Source {
    int fd;
    void (Service::*handle)();
  };
  for (;;) {
    std::vector<Source> sources{
        {camera_->eventFd(), &Service::onCamera},
        {worker_->eventFd(), &Service::onRendered},
        {display_->eventFd(), &Service::onFlips},
        {status_timer_->fd(), &Service::onStatusTimer},
        {watchdog_timer_->fd(), &Service::onWatchdogTimer},
        {retry_timer_->fd(), &Service::onRetryTimer},
        {link_timer_->fd(), &Service::onLinkTimer},
    };
    if (buttons_ && buttons_->running()) {
      sources.push_back({buttons_->eventFd(), &Service::onButtons});
    }
    if (signals_) {
      sources.push_back({signals_->fd(), &Service::onSignal});
    }
    std::vector<pollfd> fds;
    for (const Source& s : sources) {
      fds.push_back({s.fd, POLLIN, 0});
    }
    // Lockstep: never block while simulated time could move instead; but
    // wait (in real time) for a render in progress, which the simulated
    // world must not overtake.
    int timeout_ms = -1;
    if (sim_clock_ && !worker_->busy()) {
      timeout_ms = 0;
    }
    const int n = ::poll(fds.data(), fds.size(), timeout_ms);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      logError("poll: {}", std::strerror(errno));
      return kExitInternalError;
    }
    if (n == 0 && sim_clock_) {
      const auto next = sim_clock_->nextDeadlineNs();
      if (!next) {
        logError("simulation: nothing left to happen (no device waits for a time)");
        return kExitInternalError;
      }
      sim_clock_->advanceTo(std::max(*next, sim_clock_->nowNs()));
      continue;
    }
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].revents & (POLLIN | POLLERR | POLLHUP)) {
        (this->*sources[i].handle)();
        if (stop_requested_) {
          return exit_code_;
        }
      }
    }
  }
}

// --- camera -----------------------------------------------------------------

void Service::onCamera() {
  while (auto message = camera_->take()) {
    if (auto* change = std::get_if<hal::CameraStateChange>(&*message)) {
      onCameraState(*change);
      continue;
    }
    RgbdFrame& frame = std::get<RgbdFrame>(*message);
    last_camera_frame_ns_ = clock_.nowNs();
    if (controls_.frozen()) {
      ++frozen_skipped_;
      continue;
    }
    last_frame_ = std::move(frame);
    submitRender();
  }
}

void Service::onCameraState(const hal::CameraStateChange& change) {
  switch (change.event) {
    case hal::CameraEvent::Streaming:
      camera_state_ = hal::CameraState::Streaming;
      camera_reason_.clear();
      retry_delay_ns_ = 0;
      retry_timer_->disarm();
      logInfo("camera: streaming");
      camera_streamed_ = true;
      last_camera_frame_ns_ = clock_.nowNs();
      sendReadyIfUp();
      break;
    case hal::CameraEvent::Stalled:
      camera_state_ = hal::CameraState::Stalled;
      camera_reason_ = change.reason;
      logWarning("camera: stalled ({}); showing the last frame", change.reason);
      break;
    case hal::CameraEvent::Disconnected:
      camera_state_ = hal::CameraState::Disconnected;
      retry_delay_ns_ = 0;
      armCameraRetry("disconnected: " + change.reason);
      break;
    case hal::CameraEvent::Reconnected:
      camera_state_ = hal::CameraState::Starting;
      camera_reason_.clear();
      retry_timer_->disarm();
      logInfo("camera: reconnected");
      break;
  }
  updateStatus();
}

void Service::onRetryTimer() {
  if (!retry_timer_->consume()) {
    return;
  }
  if (camera_state_ != hal::CameraState::Disconnected) {
    return;  // it came back by itself
  }
  logInfo("camera: restarting");
  tryStartCamera();
  updateStatus();
}

// --- rendering and presenting -----------------------------------------------

void Service::submitRender() {
  if (!last_frame_) {
    return;
  }
  RenderJob job;
  job.frame = *last_frame_;  // kept for re-rendering on a preset change
  job.method = controls_.method();
  job.depth_mm = controls_.preset().depth_mm;
  job.preset_name = controls_.preset().name;
  job.mirror = config_.service.mirror;
  job.id = ++next_job_;
  if (render_started_ns_ < 0) {
    render_started_ns_ = clock_.nowNs();
  }
  worker_->submit(std::move(job));
}

void Service::onRendered() {
  auto rendered = worker_->take();
  if (!rendered) {
    return;
  }
  render_started_ns_ = worker_->busy() ? clock_.nowNs() : -1;
  if (rendered->error) {
    if (render_fault_.empty()) {
      logError("render: {}", *rendered->error);
    }
    render_fault_ = "render: " + *rendered->error;
    updateStatus();
    return;
  }
  render_fault_.clear();
  eia_ = std::move(rendered->eia);
  eia_depth_mm_ = rendered->depth_mm;
  eia_method_ = rendered->method;
  eia_preset_name_ = std::move(rendered->preset_name);
  present(true);
}

void Service::present(bool new_eia) {
  if (!display_up_) {
    return;
  }
  if (!display_->currentMode()) {
    // A panel that came back but could not take its mode again.
    if (Status s = setUpDisplay(); !s) {
      display_fault_ = "display: " + s.error().message;
      return;
    }
  }
  if (!eia_.empty()) {
    if (eia_.size() == eia_rect_.size()) {
      eia_.copyTo(panel_(eia_rect_));
    } else {
      render_fault_ = "render: EIA of the wrong size (configuration changed?)";
    }
  }
  if (status_rect_) {
    status_panel_.draw(panel_, *status_rect_, status_);
  }
  // A refresh that replaces a queued new picture still carries it.
  if (!new_eia && display_->frameQueued() && !in_flight_.empty() &&
      in_flight_.rbegin()->second.new_eia) {
    new_eia = true;
  }
  const uint64_t sequence = ++next_sequence_;
  const bool keep = on_presented || (new_eia && options_.dump_every > 0);
  in_flight_[sequence] = PanelRecord{keep ? panel_.clone() : cv::Mat(),
                                     eia_preset_name_,
                                     eia_depth_mm_,
                                     eia_method_,
                                     status_,
                                     new_eia};
  // Only the newest two can still be shown (one in flight, one queued).
  while (in_flight_.size() > 2) {
    in_flight_.erase(in_flight_.begin());
  }
  if (Status s = display_->present(panel_, sequence); !s) {
    in_flight_.erase(sequence);
    if (display_fault_.empty()) {
      logError("display: {}", s.error().message);
    }
    display_fault_ = "display: " + s.error().message;
    onLinkTimer();  // a failed commit may be an unplugged panel
  }
}

void Service::onFlips() {
  while (auto flip = display_->takeFlip()) {
    const auto record = in_flight_.find(flip->sequence);
    if (flip->error) {
      if (display_fault_.empty()) {
        logError("display: {}", flip->error->message);
      }
      display_fault_ = "display: " + flip->error->message;
      if (record != in_flight_.end()) {
        in_flight_.erase(record);
      }
      continue;
    }
    display_fault_.clear();
    last_flip_ns_ = flip->timestamp_ns;
    if (record == in_flight_.end()) {
      continue;
    }
    const PanelRecord& shown = record->second;
    if (shown.new_eia) {
      ++presented_;
    }
    PresentedFrame frame;
    frame.new_eia = shown.new_eia;
    frame.number = presented_;
    frame.timestamp_ns = flip->timestamp_ns;
    frame.panel = &shown.panel;
    frame.eia_rect = eia_rect_;
    frame.preset_name = shown.preset_name;
    frame.depth_mm = shown.depth_mm;
    frame.method = shown.method;
    frame.status = shown.status;
    if (shown.new_eia && options_.dump_every > 0 &&
        presented_ % static_cast<uint64_t>(options_.dump_every) == 0) {
      dumpFrame(frame);
    }
    if (on_presented) {
      on_presented(frame);
    }
    const bool new_eia = shown.new_eia;
    in_flight_.erase(in_flight_.begin(), std::next(record));  // `shown` is gone from here on
    if (!new_eia) {
      continue;
    }
    if (options_.max_frames && presented_ >= *options_.max_frames) {
      logInfo("presented {} frames, as asked", presented_);
      stop_requested_ = true;
      return;
    }
  }
}

void Service::dumpFrame(const PresentedFrame& frame) {
  if (frame.panel == nullptr || frame.panel->empty()) {
    return;
  }
  const std::string number = fmt::format("{:06d}", frame.number);
  const auto panel_path = options_.dump_dir / ("panel-" + number + ".png");
  const auto eia_path = options_.dump_dir / ("eia-" + number + ".png");
  Status written = writeImage(panel_path, *frame.panel);
  if (written) {
    written = writeImage(eia_path, (*frame.panel)(frame.eia_rect));
  }
  if (!written) {
    logError("dump: {}", written.error().message);
  }
}

void Service::onLinkTimer() {
  if (link_timer_->consume()) {
    link_timer_->arm(clock_.nowNs() + kLinkCheckNs);
  }
  switch (display_->checkLink()) {
    case hal::DisplayLink::Connected:
      break;
    case hal::DisplayLink::Disconnected:
      if (display_fault_.find("unplugged") == std::string::npos) {
        logWarning("display: unplugged; waiting for it to return");
      }
      display_fault_ = "display: unplugged";
      updateStatus();
      break;
    case hal::DisplayLink::Restored:
      logInfo("display: back; mode set again");
      display_fault_.clear();
      in_flight_.clear();
      updateStatus();
      present(false);
      break;
  }
}

// --- buttons ----------------------------------------------------------------

void Service::onButtons() {
  while (auto event = buttons_->take()) {
    if (on_button) {
      on_button(*event);
    }
    const ControlChange change = controls_.onButton(*event);
    if (!change.any()) {
      continue;
    }
    logInfo("button {} {}: preset {} ({}), {}{}", event->button, hal::toString(event->action),
            controls_.preset().name, formatDepth(controls_.preset().depth_mm),
            methodName(controls_.method()), controls_.frozen() ? ", frozen" : "");
    if (change.preset) {
      if (Status s = buttons_->showActivePreset(controls_.presetIndex()); !s) {
        logWarning("buttons: preset LED: {}", s.error().message);
      }
    }
    updateStatus();
    // Show the change at once, on the held frame if no new one is coming.
    if (change.preset || change.method) {
      submitRender();
    } else {
      present(false);
    }
  }
}

// --- health -----------------------------------------------------------------

bool Service::alive() const {
  const int64_t now = clock_.nowNs();
  const int64_t max_age = int64_t{config_.service.watchdog_frame_age_ms} * hal::kNsPerMs;
  if (camera_state_ == hal::CameraState::Stalled) {
    return false;  // a hung camera: let systemd restart us
  }
  if (render_started_ns_ >= 0 && now - render_started_ns_ > max_age) {
    return false;  // a hung renderer
  }
  if (display_->flipPending() && last_flip_ns_ > 0 && now - last_flip_ns_ > max_age) {
    return false;  // flips stopped completing
  }
  // Frames arrive, or the service is deliberately waiting (a camera being
  // retried, a frozen picture).
  return camera_state_ == hal::CameraState::Disconnected || controls_.frozen() ||
         now - last_camera_frame_ns_ <= max_age;
}

void Service::onWatchdogTimer() {
  if (!watchdog_timer_->consume()) {
    return;
  }
  const auto interval = notifier_.watchdogIntervalNs();
  if (!interval) {
    return;
  }
  watchdog_timer_->arm(clock_.nowNs() + *interval / 2);
  if (ready_sent_ && alive()) {
    notifier_.notify("WATCHDOG=1");
    ++watchdog_pings_;
  }
}

void Service::sendReadyIfUp() {
  if (ready_sent_ || !display_up_ || !camera_streamed_) {
    return;
  }
  ready_sent_ = true;
  logInfo("ready: preset {} ({}), {}", controls_.preset().name,
          formatDepth(controls_.preset().depth_mm), methodName(controls_.method()));
  notifier_.notify("READY=1\nSTATUS=running");
}

void Service::onStatusTimer() {
  if (status_timer_->consume()) {
    status_timer_->arm(clock_.nowNs() +
                       int64_t{config_.service.status_interval_ms} * hal::kNsPerMs);
  }
  const int64_t now = clock_.nowNs();
  if (last_status_ns_ >= 0 && now > last_status_ns_) {
    fps_ = static_cast<double>(presented_ - flips_at_last_status_) * hal::kNsPerSecond /
           static_cast<double>(now - last_status_ns_);
  }
  last_status_ns_ = now;
  flips_at_last_status_ = presented_;
  updateStatus();
  std::string state = "STATUS=" + controls_.preset().name + " " +
                      formatDepth(controls_.preset().depth_mm) + ", " +
                      methodName(controls_.method()) + fmt::format(", {:.1f} fps, camera ", fps_) +
                      hal::toString(camera_state_);
  if (!display_fault_.empty()) {
    state += ", " + display_fault_;
  }
  if (!ready_sent_) {
    // Still waiting for the camera: keep systemd from timing the start out
    // while the panel says what is missing.
    state += fmt::format("\nEXTEND_TIMEOUT_USEC={}", kStartTimeoutExtendNs / 1000 * 2);
  }
  notifier_.notify(state);
  if (now - last_counters_log_ns_ >= kCountersLogNs) {
    last_counters_log_ns_ = now;
    logCounters();
  }
  if (status_rect_) {
    present(false);  // the frame rate and camera state on the panel
  }
}

void Service::logCounters() {
  const hal::CameraStats c = camera_->stats();
  const RenderWorkerStats r = worker_->stats();
  const hal::DisplayStats& d = display_->stats();
  std::string line = fmt::format(
      "counters: camera {} received, {} dropped (consumer slow), {} missing in {} gaps, {} "
      "stalls, {} disconnects, {} held back while frozen; render {} done, {} replaced, {} "
      "failed; display {} flips, {} replaced, {} commit failures",
      c.received, c.dropped_in_mailbox, c.frames_missing, c.sequence_gaps, c.stalls, c.disconnects,
      frozen_skipped_, r.rendered, r.replaced, r.failed, d.flips, d.replaced, d.commit_failures);
  if (line != last_counters_) {
    logInfo("{}", line);
    last_counters_ = std::move(line);
  }
}

void Service::updateStatus() {
  StatusLines lines;
  const DepthPreset& p = controls_.preset();
  lines.push_back({"Lenslet", false});
  lines.push_back({fmt::format("Preset {}/{}: {} - {}", controls_.presetIndex() + 1,
                               config_.presets.size(), p.name, formatDepth(p.depth_mm)),
                   false});
  lines.push_back({std::string("Method: ") + methodName(controls_.method()) +
                       (controls_.frozen() ? " (frozen)" : ""),
                   false});
  lines.push_back({fmt::format("Frame rate: {:.1f} fps", fps_), false});
  std::string camera = std::string("Camera: ") + hal::toString(camera_state_);
  const bool camera_fault =
      camera_state_ == hal::CameraState::Stalled || camera_state_ == hal::CameraState::Disconnected;
  if (camera_fault && !camera_reason_.empty()) {
    camera += " - " + camera_reason_;
  }
  if (camera_state_ == hal::CameraState::Disconnected) {
    const int64_t in = retry_at_ns_ - clock_.nowNs();
    camera += in > 0 ? fmt::format(", retry in {:.1f} s", static_cast<double>(in) / 1e9)
                     : std::string(", retrying");
  }
  lines.push_back({camera, camera_fault});
  for (const std::string* fault : {&display_fault_, &render_fault_, &buttons_fault_}) {
    if (!fault->empty()) {
      lines.push_back({"Fault: " + *fault, true});
    }
  }
  status_ = std::move(lines);
}

// --- signals and reload -----------------------------------------------------

void Service::onSignal() {
  while (auto signal = signals_->take()) {
    if (*signal == ServiceSignal::Terminate) {
      logInfo("SIGTERM: shutting down");
      exit_code_ = kExitOk;
      stop_requested_ = true;
      return;
    }
    reload();
  }
}

void Service::reload() {
  notifier_.notify("RELOADING=1");
  if (!options_.reload) {
    logWarning("SIGHUP: this run has no configuration file to reload");
    notifier_.notify("READY=1");
    return;
  }
  Result<UnitConfig> next = options_.reload();
  if (!next) {
    logError("SIGHUP: new configuration refused, the running one is kept: {}",
             next.error().message);
    notifier_.notify("READY=1");
    return;
  }
  const ServiceSpec& was = config_.service;
  const ServiceSpec& now = next->service;
  if (now.camera.backend != was.camera.backend || now.display.backend != was.display.backend ||
      now.buttons.backend != was.buttons.backend ||
      next->display.panel_width_px != config_.display.panel_width_px ||
      next->display.panel_height_px != config_.display.panel_height_px) {
    logWarning(
        "SIGHUP: backends and panel size take effect at the next start; the rest is applied now");
    next->service.camera = was.camera;
    next->service.display = was.display;
    next->service.buttons = was.buttons;
    next->display.panel_width_px = config_.display.panel_width_px;
    next->display.panel_height_px = config_.display.panel_height_px;
  }
  const cv::Rect new_rect = eiaRectOf(*next);
  config_ = std::move(*next);
  controls_.reconfigure(config_);
  worker_->reconfigure(config_);
  const bool moved = new_rect != eia_rect_;
  if (moved) {
    eia_rect_ = new_rect;
    eia_.release();
  }
  layOutPanel(moved);
  logInfo("SIGHUP: configuration reloaded from {}; preset {} ({})", config_.source,
          controls_.preset().name, formatDepth(controls_.preset().depth_mm));
  updateStatus();
  submitRender();
  notifier_.notify("READY=1");
}

}  // namespace lenslet::firmware

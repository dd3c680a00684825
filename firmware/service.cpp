#include "firmware/service.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>
#include <vector>

#include <poll.h>

#include "firmware/log.h"
#include "firmware/timers.h"

namespace lenslet::firmware {
namespace {

template <typename Device>
Device& required(const std::unique_ptr<Device>& device) {
  if (!device) {
    throw std::invalid_argument("Service: a camera and a display are required");
  }
  return *device;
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
      signals_(signals),
      options_(std::move(options)),
      camera_supervisor_(required(camera_), clock_, config_.service),
      presenter_(required(display_), clock_, config_, options_.dump_dir, options_.dump_every),
      health_(clock_, notifier, config_.service),
      controls_(config_),
      status_timer_(makeTimer(clock_, "status")) {}

Service::~Service() = default;

int Service::run() {
  int code = startUp();
  if (code == kExitOk) {
    code = loop();
  }
  shutDown();
  return code;
}

// --- start-up and shut-down -------------------------------------------------

int Service::startUp() {
  health_.starting();
  if (Status s = presenter_.setUp(); !s) {
    logError("display: {} ({} error)", s.error().message, errorKindName(s.error().kind));
    health_.displayFailed(s.error().message);
    return exitCodeFor(s.error().kind);
  }
  worker_ = std::make_unique<RenderWorker>(config_);
  startButtons();
  if (!cameraGoesOn(camera_supervisor_.start())) {
    return exit_code_;
  }
  status_timer_->arm(clock_.nowNs());
  presenter_.startLinkChecks();
  health_.startWatchdog();
  updateStatus();
  present(false);  // the status panel, before the first camera frame
  return kExitOk;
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

bool Service::cameraGoesOn(const Status& started) {
  if (!started) {
    logError("camera: {} ({} error)", started.error().message, errorKindName(started.error().kind));
    exit_code_ = exitCodeFor(started.error().kind);
    stop_requested_ = true;
    return false;
  }
  return true;
}

void Service::shutDown() {
  health_.stopping();
  logInfo("stopping after {} presented frames", presenter_.presented());
  if (worker_) {
    health_.logCounters(counters(), /*always=*/true);  // the counters at exit, even if unchanged
  }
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
        {presenter_.eventFd(), &Service::onFlips},
        {status_timer_->fd(), &Service::onStatusTimer},
        {health_.watchdogFd(), &Service::onWatchdogTimer},
        {camera_supervisor_.retryFd(), &Service::onRetryTimer},
        {presenter_.linkFd(), &Service::onLinkTimer},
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
      camera_supervisor_.onStateChange(*change);
      if (change->event == hal::CameraEvent::Streaming) {
        health_.sendReadyIfUp(presenter_.up(), camera_supervisor_.streamed(), snapshot());
      }
      updateStatus();
      continue;
    }
    RgbdFrame& frame = std::get<RgbdFrame>(*message);
    camera_supervisor_.noteFrame();
    if (controls_.frozen()) {
      ++frozen_skipped_;
      continue;
    }
    last_frame_ = std::move(frame);
    submitRender();
  }
}

void Service::onRetryTimer() {
  if (!camera_supervisor_.retryDue()) {
    return;
  }
  if (cameraGoesOn(camera_supervisor_.restart())) {
    updateStatus();
  }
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
  if (on_rendered) {
    on_rendered(*rendered);
  }
  presenter_.setEia(std::move(rendered->eia), std::move(rendered->preset_name), rendered->depth_mm,
                    rendered->method, rendered->camera_sequence);
  present(true);
}

void Service::present(bool new_eia) {
  const PresentOutcome outcome = presenter_.present(
      new_eia, status_, static_cast<bool>(on_presented) && options_.observer_sees_panels);
  if (outcome.eia_wrong_size) {
    render_fault_ = "render: EIA of the wrong size (configuration changed?)";
  }
  if (outcome.commit_failed) {
    checkDisplayLink();  // a failed commit may be an unplugged panel
  }
}

void Service::onFlips() {
  presenter_.onFlips([this](const PresentedFrame& frame) {
    if (on_presented) {
      on_presented(frame);
    }
    if (frame.new_eia && options_.max_frames && frame.number >= *options_.max_frames) {
      logInfo("presented {} frames, as asked", frame.number);
      stop_requested_ = true;
      return false;
    }
    return true;
  });
}

void Service::onLinkTimer() {
  checkDisplayLink();
}

void Service::checkDisplayLink() {
  switch (presenter_.checkLink()) {
    case hal::DisplayLink::Connected:
      break;
    case hal::DisplayLink::Disconnected:
      updateStatus();
      break;
    case hal::DisplayLink::Restored:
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

// --- health and status ------------------------------------------------------

StatusSnapshot Service::snapshot() const {
  StatusSnapshot s;
  const DepthPreset& preset = controls_.preset();
  s.preset_index = controls_.presetIndex();
  s.preset_count = config_.presets.size();
  s.preset_name = preset.name;
  s.preset_depth_mm = preset.depth_mm;
  s.method = controls_.method();
  s.frozen = controls_.frozen();
  s.fps = health_.fps();
  s.camera_state = camera_supervisor_.state();
  s.camera_reason = camera_supervisor_.reason();
  s.retry_in_ns = camera_supervisor_.retryAtNs() - clock_.nowNs();
  s.display_fault = presenter_.fault();
  s.render_fault = render_fault_;
  s.buttons_fault = buttons_fault_;
  return s;
}

Liveness Service::liveness() const {
  Liveness l;
  l.camera_state = camera_supervisor_.state();
  l.frozen = controls_.frozen();
  l.last_camera_frame_ns = camera_supervisor_.lastFrameNs();
  l.render_started_ns = render_started_ns_;
  l.flip_pending = presenter_.flipPending();
  l.last_flip_ns = presenter_.lastFlipNs();
  return l;
}

void Service::updateStatus() {
  status_ = statusText(snapshot());
}

void Service::onWatchdogTimer() {
  health_.onWatchdogTimer(liveness());
}

void Service::onStatusTimer() {
  if (status_timer_->consume()) {
    status_timer_->arm(clock_.nowNs() +
                       int64_t{config_.service.status_interval_ms} * hal::kNsPerMs);
  }
  health_.measureFrameRate(presenter_.presented());
  updateStatus();
  health_.sendStatus(snapshot());
  if (health_.countersDue()) {
    health_.logCounters(counters());
  }
  if (presenter_.showsStatus()) {
    present(false);  // the frame rate and camera state on the panel
  }
}

std::string Service::counters() const {
  return countersLine(camera_->stats(), frozen_skipped_, worker_->stats(), display_->stats(),
                      camera_->backendCounters());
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
  health_.reloading();
  if (!options_.reload) {
    logWarning("SIGHUP: this run has no configuration file to reload");
    health_.reloaded();
    return;
  }
  Result<UnitConfig> next = options_.reload();
  if (!next) {
    logError("SIGHUP: new configuration refused, the running one is kept: {}",
             next.error().message);
    health_.reloaded();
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
  config_ = std::move(*next);
  controls_.reconfigure(config_);
  worker_->reconfigure(config_);
  camera_supervisor_.reconfigure(config_.service);
  health_.reconfigure(config_.service);
  presenter_.reconfigure(config_);
  logInfo("SIGHUP: configuration reloaded from {}; preset {} ({})", config_.source,
          controls_.preset().name, formatDepth(controls_.preset().depth_mm));
  updateStatus();
  submitRender();
  health_.reloaded();
}

}  // namespace lenslet::firmware

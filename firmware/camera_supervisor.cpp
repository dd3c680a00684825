#include "firmware/camera_supervisor.h"

#include <algorithm>

#include <fmt/format.h>

#include "firmware/log.h"
#include "firmware/timers.h"

namespace lenslet::firmware {
namespace {

std::string formatMs(int64_t ns) {
  return fmt::format("{:.0f} ms", static_cast<double>(ns) / hal::kNsPerMs);
}

}  // namespace

CameraSupervisor::CameraSupervisor(hal::DepthCamera& camera, hal::Clock& clock,
                                   const ServiceSpec& spec)
    : camera_(camera), clock_(clock), retry_timer_(makeTimer(clock, "camera retry")) {
  reconfigure(spec);
}

void CameraSupervisor::reconfigure(const ServiceSpec& spec) {
  initial_delay_ns_ = int64_t{spec.camera_retry_initial_ms} * hal::kNsPerMs;
  max_delay_ns_ = int64_t{spec.camera_retry_max_ms} * hal::kNsPerMs;
}

Status CameraSupervisor::start() {
  if (camera_.running()) {
    camera_.stop();
  }
  if (Status s = camera_.start(); !s) {
    if (s.error().kind != ErrorKind::Device) {
      state_ = hal::CameraState::Stopped;
      reason_ = s.error().message;
      return s;
    }
    state_ = hal::CameraState::Disconnected;
    armRetry(s.error().message);
    return Ok{};
  }
  state_ = hal::CameraState::Starting;
  reason_.clear();
  last_frame_ns_ = clock_.nowNs();
  return Ok{};
}

void CameraSupervisor::armRetry(const std::string& why) {
  retry_delay_ns_ =
      retry_delay_ns_ == 0 ? initial_delay_ns_ : std::min(max_delay_ns_, retry_delay_ns_ * 2);
  retry_at_ns_ = clock_.nowNs() + retry_delay_ns_;
  retry_timer_->arm(retry_at_ns_);
  reason_ = why;
  logWarning("camera: {}; retrying in {}", why, formatMs(retry_delay_ns_));
}

void CameraSupervisor::onStateChange(const hal::CameraStateChange& change) {
  switch (change.event) {
    case hal::CameraEvent::Streaming:
      state_ = hal::CameraState::Streaming;
      reason_.clear();
      retry_delay_ns_ = 0;
      retry_timer_->disarm();
      logInfo("camera: streaming");
      streamed_ = true;
      last_frame_ns_ = clock_.nowNs();
      break;
    case hal::CameraEvent::Stalled:
      state_ = hal::CameraState::Stalled;
      reason_ = change.reason;
      logWarning("camera: stalled ({}); showing the last frame", change.reason);
      break;
    case hal::CameraEvent::Disconnected:
      state_ = hal::CameraState::Disconnected;
      retry_delay_ns_ = 0;  // a camera that streamed and went away: start over
      armRetry("disconnected: " + change.reason);
      break;
    case hal::CameraEvent::Reconnected:
      state_ = hal::CameraState::Starting;
      reason_.clear();
      retry_timer_->disarm();
      logInfo("camera: reconnected");
      break;
  }
}

bool CameraSupervisor::retryDue() {
  if (!retry_timer_->consume()) {
    return false;
  }
  return state_ == hal::CameraState::Disconnected;  // else it came back by itself
}

Status CameraSupervisor::restart() {
  logInfo("camera: restarting");
  return start();
}

}  // namespace lenslet::firmware

#include "hal/depth_camera.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace lenslet::hal {
namespace {

// Bounds the queue when a consumer stops taking: beyond this many messages
// the oldest goes (a flapping device would otherwise grow it for ever).
constexpr size_t kMaxQueued = 64;

template <typename T>
T orThrow(Result<T> result, const char* what) {
  if (!result) {
    throw std::runtime_error(std::string(what) + ": " + result.error().message);
  }
  return std::move(result).value();
}

}  // namespace

const char* toString(CameraEvent event) {
  switch (event) {
    case CameraEvent::Streaming:
      return "streaming";
    case CameraEvent::Stalled:
      return "stalled";
    case CameraEvent::Disconnected:
      return "disconnected";
    case CameraEvent::Reconnected:
      return "reconnected";
  }
  return "?";
}

const char* toString(CameraState state) {
  switch (state) {
    case CameraState::Stopped:
      return "stopped";
    case CameraState::Starting:
      return "starting";
    case CameraState::Streaming:
      return "streaming";
    case CameraState::Stalled:
      return "stalled";
    case CameraState::Disconnected:
      return "disconnected";
  }
  return "?";
}

DepthCamera::DepthCamera(Clock& clock, CameraOptions options)
    : clock_(clock),
      options_(options),
      ready_fd_(orThrow(makeEventFd(), "depth camera")),
      stall_timer_(orThrow(clock.createTimer(), "depth camera")),
      group_(orThrow(PollGroup::create(), "depth camera")) {
  if (options_.stall_timeout_ns <= 0) {
    throw std::invalid_argument("DepthCamera: stall_timeout_ns must be positive");
  }
  orThrow(group_.add(ready_fd_.get()), "depth camera");
  orThrow(group_.add(stall_timer_->fd()), "depth camera");
}

DepthCamera::~DepthCamera() = default;

Status DepthCamera::start() {
  if (running_) {
    throw std::logic_error("DepthCamera::start: already started");
  }
  const int64_t now = clock_.nowNs();
  {
    const std::lock_guard lock(mutex_);
    queue_.clear();
    drainEventFd(ready_fd_.get());
    stats_ = {};
    last_sequence_.reset();
    last_activity_ns_ = now;
    state_ = CameraState::Starting;
  }
  stall_timer_->arm(now + options_.stall_timeout_ns);
  running_ = true;
  Status status = startDevice();
  if (!status) {
    running_ = false;
    stall_timer_->disarm();
    const std::lock_guard lock(mutex_);
    state_ = CameraState::Stopped;
    queue_.clear();
    drainEventFd(ready_fd_.get());
  }
  return status;
}

void DepthCamera::stop() {
  if (!running_) {
    return;
  }
  stopDevice();
  running_ = false;
  stall_timer_->disarm();
  const std::lock_guard lock(mutex_);
  state_ = CameraState::Stopped;
  queue_.clear();
  drainEventFd(ready_fd_.get());
}

void DepthCamera::pushLocked(CameraMessage message) {
  if (queue_.size() >= kMaxQueued) {
    if (std::holds_alternative<RgbdFrame>(queue_.front())) {
      ++stats_.dropped_in_mailbox;
    }
    queue_.pop_front();
  }
  queue_.push_back(std::move(message));
  signalEventFd(ready_fd_.get());
}

void DepthCamera::stallLocked(int64_t stall_time_ns) {
  state_ = CameraState::Stalled;
  ++stats_.stalls;
  pushLocked(CameraStateChange{
      CameraEvent::Stalled, stall_time_ns,
      "no frame for " + std::to_string(options_.stall_timeout_ns / kNsPerMs) + " ms"});
}

void DepthCamera::deliverFrame(RgbdFrame frame) {
  const int64_t now = clock_.nowNs();
  const std::lock_guard lock(mutex_);
  if (state_ == CameraState::Stopped || state_ == CameraState::Disconnected) {
    ++stats_.discarded;
    return;
  }
  // A stall the event loop did not get to see (it was late, or time jumped).
  if ((state_ == CameraState::Starting || state_ == CameraState::Streaming) &&
      now - last_activity_ns_ >= options_.stall_timeout_ns) {
    stallLocked(last_activity_ns_ + options_.stall_timeout_ns);
  }
  if (state_ != CameraState::Streaming) {
    state_ = CameraState::Streaming;
    pushLocked(CameraStateChange{CameraEvent::Streaming, now, {}});
  }
  ++stats_.received;
  if (last_sequence_) {
    if (frame.sequence == *last_sequence_) {
      ++stats_.repeated;
    } else if (frame.sequence > *last_sequence_ + 1) {
      ++stats_.sequence_gaps;
      stats_.frames_missing += frame.sequence - *last_sequence_ - 1;
    }
  }
  last_sequence_ = frame.sequence;
  last_activity_ns_ = now;
  const auto older = std::find_if(queue_.begin(), queue_.end(), [](const CameraMessage& m) {
    return std::holds_alternative<RgbdFrame>(m);
  });
  if (older != queue_.end()) {
    queue_.erase(older);
    ++stats_.dropped_in_mailbox;
  }
  pushLocked(std::move(frame));
}

void DepthCamera::notifyDisconnected(std::string reason) {
  const int64_t now = clock_.nowNs();
  const std::lock_guard lock(mutex_);
  if (state_ == CameraState::Stopped || state_ == CameraState::Disconnected) {
    return;
  }
  state_ = CameraState::Disconnected;
  ++stats_.disconnects;
  pushLocked(CameraStateChange{CameraEvent::Disconnected, now, std::move(reason)});
}

void DepthCamera::notifyReconnected() {
  const int64_t now = clock_.nowNs();
  const std::lock_guard lock(mutex_);
  if (state_ != CameraState::Disconnected) {
    return;
  }
  state_ = CameraState::Starting;
  last_activity_ns_ = now;
  last_sequence_.reset();
  pushLocked(CameraStateChange{CameraEvent::Reconnected, now, {}});
}

std::optional<int64_t> DepthCamera::checkStall() {
  stall_timer_->consume();
  const int64_t now = clock_.nowNs();
  const std::lock_guard lock(mutex_);
  if (state_ != CameraState::Starting && state_ != CameraState::Streaming) {
    return std::nullopt;
  }
  const int64_t deadline = last_activity_ns_ + options_.stall_timeout_ns;
  if (now >= deadline) {
    stallLocked(deadline);
    return std::nullopt;
  }
  return deadline;
}

std::optional<CameraMessage> DepthCamera::take() {
  if (!running_) {
    return std::nullopt;
  }
  // The timer is re-armed outside mutex_ (a lockstep clock's timers take the
  // clock's lock).
  if (const std::optional<int64_t> deadline = checkStall()) {
    stall_timer_->arm(*deadline);
  } else {
    stall_timer_->disarm();
  }
  const std::lock_guard lock(mutex_);
  if (queue_.empty()) {
    drainEventFd(ready_fd_.get());
    return std::nullopt;
  }
  CameraMessage message = std::move(queue_.front());
  queue_.pop_front();
  if (std::holds_alternative<RgbdFrame>(message)) {
    ++stats_.delivered;
  }
  if (queue_.empty()) {
    drainEventFd(ready_fd_.get());
  }
  return message;
}

CameraState DepthCamera::state() const {
  const std::lock_guard lock(mutex_);
  return state_;
}

CameraStats DepthCamera::stats() const {
  const std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace lenslet::hal

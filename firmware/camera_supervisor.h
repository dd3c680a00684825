#pragma once
// Camera supervision: the camera's state as the service sees it, why it is
// not streaming, and the restart of a camera that went away. The delay
// before a restart doubles from service.camera_retry_initial_ms up to
// service.camera_retry_max_ms over failed starts in a row, and starts over
// at the initial delay once the camera streams or its backend reports it
// lost.
//
// Only device errors are retried: a camera that cannot start for any other
// reason (a bad file it names, a broken promise) will not start on the next
// try either, so start() hands that error to the service, which exits with
// it.
//
// Threads: everything runs on the event loop, which also takes the camera's
// messages and hands the state changes here.

#include <cstdint>
#include <memory>
#include <string>

#include "config/unit_config.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "pipeline/core/result.h"

namespace lenslet::firmware {

class CameraSupervisor {
 public:
  // The camera is created, not started. Throws std::runtime_error if the
  // retry timer cannot be made.
  CameraSupervisor(hal::DepthCamera& camera, hal::Clock& clock, const ServiceSpec& spec);

  // The retry delays of a new configuration (SIGHUP), from the next retry on.
  void reconfigure(const ServiceSpec& spec);

  // Starts the camera (stopping it first if it runs). A device error leaves
  // it Disconnected with a retry armed, and is not returned; any other error
  // is returned and nothing is retried.
  Status start();

  // A state change the camera reported.
  void onStateChange(const hal::CameraStateChange& change);

  // A frame arrived.
  void noteFrame() { last_frame_ns_ = clock_.nowNs(); }

  // Readable when a retry is due.
  int retryFd() const { return retry_timer_->fd(); }

  // Consumes the retry timer; true if the retry is due and the camera is
  // still away, so that restart() should follow.
  bool retryDue();

  // start() again, after a retry came due.
  Status restart();

  hal::CameraState state() const { return state_; }
  // Why it stalled or went away (the last start error, the backend's
  // reason); empty while it starts or streams.
  const std::string& reason() const { return reason_; }
  // Whether it has streamed at least once.
  bool streamed() const { return streamed_; }
  // The newest frame, or the latest (re)start of the stream.
  int64_t lastFrameNs() const { return last_frame_ns_; }
  // The delay of the retry armed last; 0 once the camera streams (the next
  // delay is then the initial one).
  int64_t retryDelayNs() const { return retry_delay_ns_; }
  // When the armed retry is due (meaningful while Disconnected).
  int64_t retryAtNs() const { return retry_at_ns_; }

 private:
  void armRetry(const std::string& why);

  hal::DepthCamera& camera_;
  hal::Clock& clock_;
  std::unique_ptr<hal::Timer> retry_timer_;
  int64_t initial_delay_ns_ = 0;
  int64_t max_delay_ns_ = 0;
  hal::CameraState state_ = hal::CameraState::Stopped;
  std::string reason_;
  bool streamed_ = false;
  int64_t retry_delay_ns_ = 0;
  int64_t retry_at_ns_ = 0;
  int64_t last_frame_ns_ = 0;
};

}  // namespace lenslet::firmware

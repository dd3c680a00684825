#pragma once
// The depth camera interface: RGB-D frames and state changes through one
// bounded mailbox with a pollable fd.
//
// Threads. The event loop owns the camera: it calls start(), stop(), take()
// and polls eventFd(). A backend produces on its own thread (a USB transfer
// thread, a V4L2 dequeue, the simulator's thread) and hands everything to the
// base class through deliverFrame() / notifyDisconnected() /
// notifyReconnected(), the one path every backend uses.
//
// The mailbox. At most one frame waits: a new frame replaces a frame not yet
// taken (newest wins; stats().dropped_in_mailbox counts the replaced ones)
// and goes to the back of the queue. State changes are never replaced and
// keep their order relative to frames. So the consumer sees, in order,
// everything that happened, minus frames that it was too slow to take.
//
// Consumer contract: whenever eventFd() is readable, call take() until it
// returns nullopt.
//
// How each fault shows to the consumer (Streaming/Stalled are decided here in
// the base class, against the injected Clock; Disconnected/Reconnected are
// reported by the backend):
//  - Start: after start(), a Streaming message comes before the first frame.
//  - Stall (no frame for stall_timeout_ns while streaming or since start or
//    reconnect): one Stalled message, stamped last activity + timeout, and no
//    frames. When frames resume, Streaming, then the frame. The stall timer
//    is part of eventFd(), so Stalled arrives even though no frame does.
//  - Repeated frame (the device sends the same frame again): delivered like
//    any frame, with the previous sequence; stats().repeated counts it.
//  - Lost frames (sequence jumps by more than 1): the frames are delivered;
//    stats().sequence_gaps counts the jumps and frames_missing the frames.
//    A consumer that cares compares sequences itself.
//  - Disconnect: Disconnected{reason}; no frames and no Stalled until the
//    backend reports Reconnected; then Reconnected, Streaming, frames. A frame
//    that was waiting when the device went away is still delivered, before
//    Disconnected. No gap is counted across a reconnect.
//  - stop(): frames and messages not yet taken are discarded; take() returns
//    nullopt until the next start().

#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <variant>

#include "hal/clock.h"
#include "hal/poll_group.h"
#include "hal/unique_fd.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"

namespace lenslet::hal {

enum class CameraState {
  Stopped,       // not started
  Starting,      // started (or reconnected), no frame yet
  Streaming,     // frames arrive
  Stalled,       // no frame for stall_timeout_ns
  Disconnected,  // the backend lost the device
};

enum class CameraEvent {
  Streaming,     // frames (re)start: before the first frame after start, a stall or a reconnect
  Stalled,       // no frame for stall_timeout_ns
  Disconnected,  // device lost; reason says why
  Reconnected,   // device back; Streaming and frames follow
};

const char* toString(CameraEvent event);
const char* toString(CameraState state);

struct CameraStateChange {
  CameraEvent event = CameraEvent::Streaming;
  int64_t timestamp_ns = 0;  // on the camera's Clock
  std::string reason;        // Disconnected: why; Stalled: the timeout; else empty
};

using CameraMessage = std::variant<RgbdFrame, CameraStateChange>;

struct CameraStats {
  uint64_t received = 0;            // frames the backend delivered to the mailbox
  uint64_t delivered = 0;           // frames returned by take()
  uint64_t dropped_in_mailbox = 0;  // frames replaced before take() (consumer too slow)
  uint64_t sequence_gaps = 0;       // times the sequence jumped by more than 1
  uint64_t frames_missing = 0;      // sum over the gaps of the frames skipped
  uint64_t repeated = 0;            // frames with the same sequence as the previous one
  uint64_t stalls = 0;              // Stalled messages
  uint64_t disconnects = 0;         // Disconnected messages
  uint64_t discarded = 0;           // frames delivered while stopped or disconnected (ignored)
};

struct CameraOptions {
  int64_t stall_timeout_ns = 300 * kNsPerMs;  // ~9 frames at 30 Hz
};

class DepthCamera {
 public:
  virtual ~DepthCamera();

  DepthCamera(const DepthCamera&) = delete;
  DepthCamera& operator=(const DepthCamera&) = delete;

  // Starts streaming: resets the mailbox, the stats and the stall timer, then
  // calls startDevice(). An Error if the device cannot start (then the camera
  // stays stopped). Throws std::logic_error if already started.
  // Runs on: event loop.
  Status start();

  // Stops streaming (stopDevice(), then discards whatever was not taken).
  // No-op if stopped.
  // Runs on: event loop.
  void stop();

  // Runs on: event loop.
  bool running() const { return running_; }

  // Readable while a message waits or the stall timer is due.
  // Runs on: event loop.
  int eventFd() const { return group_.fd(); }

  // Takes the oldest waiting message without blocking; nullopt if none.
  // Also decides Stalled (see the top of this file).
  // Runs on: event loop.
  std::optional<CameraMessage> take();

  // The producer side's view; may be ahead of what take() has returned.
  // Runs on: any thread.
  CameraState state() const;
  CameraStats stats() const;

  // The backend's own counters for the service's counters line, e.g.
  // "v4l2 120 paired, 3 skipped (reader slow)"; empty if it keeps none.
  // Runs on: any thread.
  virtual std::string backendCounters() const { return {}; }

  // Runs on: any thread (fixed at construction).
  const CameraOptions& options() const { return options_; }

 protected:
  // Throws std::runtime_error if the eventfd or timer cannot be created
  // (start-up failure).
  DepthCamera(Clock& clock, CameraOptions options);

  // Start producing: open the device, start its thread. Frames may be
  // delivered from the moment this is called.
  // Runs on: event loop (inside start()).
  virtual Status startDevice() = 0;

  // Stop producing. Must return only when no deliver*/notify* call is running
  // or can still happen (join the thread). Derived classes call stop() in
  // their destructor.
  // Runs on: event loop (inside stop()).
  virtual void stopDevice() = 0;

  // The one delivery path. Timestamps and sequences come from the device.
  // Runs on: the backend's thread (any thread; thread-safe).
  void deliverFrame(RgbdFrame frame);
  void notifyDisconnected(std::string reason);
  void notifyReconnected();

  Clock& clock() const { return clock_; }

 private:
  void pushLocked(CameraMessage message);
  void stallLocked(int64_t stall_time_ns);
  std::optional<int64_t> checkStall();  // returns the deadline to arm, if any

  Clock& clock_;
  const CameraOptions options_;
  UniqueFd ready_fd_;  // eventfd: readable while queue_ is not empty
  std::unique_ptr<Timer> stall_timer_;
  PollGroup group_;       // ready_fd_ + stall timer
  bool running_ = false;  // event loop only

  mutable std::mutex mutex_;  // everything below
  CameraState state_ = CameraState::Stopped;
  std::deque<CameraMessage> queue_;  // at most one RgbdFrame in it
  int64_t last_activity_ns_ = 0;     // start, reconnect or the latest frame
  std::optional<uint64_t> last_sequence_;
  CameraStats stats_;
};

}  // namespace lenslet::hal

#pragma once
// The simulated depth camera: a real DepthCamera backend whose "device" is a
// FrameGenerator. Frames are captured at `fps` on the (simulated or steady)
// clock, generated and delivered on the camera's own thread through the same
// base-class path a USB camera uses, with the same metadata (sequence,
// timestamp). Faults can be injected to exercise the consumer.
//
// Timing: after start() at t0, frame slot k (k = 0, 1, ...) is at
// t0 + (k + 1) / fps, rounded to the nanosecond. A frame's timestamp is its
// slot time. Sequence numbers start at 0 and count captured frames.
//
// Faults (times relative to start(); several may be combined; where they
// overlap, disconnect beats stall beats drop beats repeat):
//  - stall {at, duration}: slots in [at, at + duration) capture nothing; the
//    sequence does not advance. The base class reports Stalled after its
//    stall timeout, then Streaming when frames resume.
//  - repeat {at, count}: the first `count` slots at or after `at` send the
//    previous frame again (same sequence, timestamp and content; a copy).
//  - drop {at, count}: the first `count` slots at or after `at` capture a
//    frame that is lost on the way: the sequence advances, nothing is
//    delivered, so the consumer sees a gap of `count`.
//  - disconnect {at, duration}: at `at`, Disconnected("simulated USB
//    disconnect"); no frames; at at + duration, Reconnected, and frames
//    resume at the next slot (the sequence continues where it stopped).
//  - A generator that throws shows as Disconnected("frame generator failed:
//    ..."), and the camera produces nothing more until restarted.
//
// Settings ([camera.sim]):
//   generator = "plane"          # a registered FrameGenerator; its settings in [camera.sim.<name>]
//   fps = 30.0                   # 1 .. 240
//   stall_timeout_ms = 300       # base-class stall detection, 1 .. 60000
//   faults = [ { kind = "stall", at_ms = 1000, duration_ms = 500 },
//              { kind = "repeat", at_ms = 2000, count = 1 },
//              { kind = "drop", at_ms = 3000, count = 2 },
//              { kind = "disconnect", at_ms = 4000, duration_ms = 1000 } ]

#include <cstdint>
#include <memory>
#include <mutex>
#include <stop_token>
#include <thread>
#include <vector>

#include "hal/backend_registry.h"
#include "hal/depth_camera.h"
#include "pipeline/core/result.h"
#include "sim/hal/frame_generator.h"

namespace lenslet::sim {

enum class CameraFaultKind { Stall, Repeat, Drop, Disconnect };

struct CameraFault {
  CameraFaultKind kind = CameraFaultKind::Stall;
  int64_t at_ns = 0;        // from start()
  int64_t duration_ns = 0;  // stall, disconnect
  int count = 1;            // repeat, drop
};

struct SimCameraOptions {
  double fps = 30.0;
  hal::CameraOptions camera;  // the base class's stall timeout
  std::vector<CameraFault> faults;
};

class SimCamera final : public hal::DepthCamera {
 public:
  // Throws std::invalid_argument for a null generator, fps outside
  // 1 .. 240 or a malformed fault.
  SimCamera(hal::Clock& clock, std::unique_ptr<FrameGenerator> generator,
            SimCameraOptions options = {});
  ~SimCamera() override;

  // The "sim" camera backend's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<hal::DepthCamera>> create(const hal::BackendContext& ctx);

  // Adds a fault (times from start()). Faults given before start() are
  // exact; one added while running takes effect from the camera thread's
  // next wake-up (the next frame slot at the latest). Each start() replays
  // all faults from the beginning. Throws std::invalid_argument for a
  // malformed fault.
  // Runs on: any thread.
  void injectFault(const CameraFault& fault);
  void clearFaults();

  // Time of slot k after start (see above).
  // Runs on: any thread.
  int64_t slotOffsetNs(uint64_t k) const;

 protected:
  Status startDevice() override;
  void stopDevice() override;

 private:
  struct FaultState {
    CameraFault fault;
    int used = 0;  // slots consumed (repeat, drop)
  };
  enum class SlotAction { Capture, Nothing, Lose, Resend };

  void run(const std::stop_token& stop, std::unique_ptr<hal::Clock::Waiter> waiter, int64_t t0);
  // Under faults_mutex_.
  bool disconnectedAtLocked(int64_t rel_ns) const;
  int64_t nextBoundaryLocked(int64_t after_rel_ns, int64_t before_rel_ns) const;
  SlotAction slotActionLocked(int64_t rel_ns);
  bool repeatPendingLocked() const;

  std::unique_ptr<FrameGenerator> generator_;
  const double fps_;
  std::mutex faults_mutex_;
  std::vector<FaultState> faults_;
  std::jthread thread_;  // last: joined before the rest is destroyed
};

}  // namespace lenslet::sim

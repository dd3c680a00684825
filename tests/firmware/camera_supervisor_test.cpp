// Camera supervision on a lockstep clock, with a camera whose start()
// results are scripted: the retry delays double from the initial delay to
// the cap over failed starts in a row, start over once the camera streams
// or its backend reports it lost, and only device errors are retried.

#include "firmware/camera_supervisor.h"

#include <cstdint>
#include <deque>
#include <string>

#include <gtest/gtest.h>

#include "config/unit_config.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"

namespace lenslet::firmware {
namespace {

constexpr int64_t kMs = hal::kNsPerMs;

// start() returns the scripted results in turn, then succeeds.
class ScriptedCamera final : public hal::DepthCamera {
 public:
  explicit ScriptedCamera(hal::Clock& clock) : DepthCamera(clock, hal::CameraOptions{}) {}
  ~ScriptedCamera() override { stop(); }

  std::deque<Status> starts;
  int start_calls = 0;

 protected:
  Status startDevice() override {
    ++start_calls;
    if (starts.empty()) {
      return Ok{};
    }
    Status next = starts.front();
    starts.pop_front();
    return next;
  }
  void stopDevice() override {}
};

ServiceSpec retrySpec(int initial_ms, int max_ms) {
  ServiceSpec spec;
  spec.camera_retry_initial_ms = initial_ms;
  spec.camera_retry_max_ms = max_ms;
  return spec;
}

hal::CameraStateChange change(hal::CameraEvent event, std::string reason = {}) {
  return {event, 0, std::move(reason)};
}

TEST(FirmwareCameraSupervisor, FailedStartsDoubleTheDelayUpToTheCap) {
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  for (int i = 0; i < 6; ++i) {
    camera.starts.push_back(Error::device("no Kinect on the bus"));
  }
  CameraSupervisor supervisor(camera, clock, retrySpec(500, 6000));
  ASSERT_TRUE(supervisor.start());

  // Six failures, at 0 ms and at each retry: delays 500, 1000, 2000, 4000,
  // then 8000 capped to 6000, and 6000 again; each retry is due that long
  // after the failure before it.
  const int64_t delay_ms[] = {500, 1000, 2000, 4000, 6000, 6000};
  const int64_t due_ms[] = {500, 1500, 3500, 7500, 13500, 19500};
  for (int i = 0; i < 6; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(supervisor.state(), hal::CameraState::Disconnected);
    EXPECT_EQ(supervisor.reason(), "no Kinect on the bus");
    EXPECT_EQ(supervisor.retryDelayNs(), delay_ms[i] * kMs);
    EXPECT_EQ(supervisor.retryAtNs(), due_ms[i] * kMs);
    clock.advanceTo(due_ms[i] * kMs - 1);
    EXPECT_FALSE(supervisor.retryDue());
    clock.advanceTo(due_ms[i] * kMs);
    ASSERT_TRUE(supervisor.retryDue());
    ASSERT_TRUE(supervisor.restart());
  }
  // The seventh start succeeds: starting, no reason, no retry pending.
  EXPECT_EQ(camera.start_calls, 7);
  EXPECT_EQ(supervisor.state(), hal::CameraState::Starting);
  EXPECT_EQ(supervisor.reason(), "");
  EXPECT_EQ(supervisor.lastFrameNs(), 19500 * kMs);
  EXPECT_FALSE(supervisor.streamed());
  clock.advanceTo(60000 * kMs);
  EXPECT_FALSE(supervisor.retryDue());
}

TEST(FirmwareCameraSupervisor, StreamingResetsTheBackoff) {
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  camera.starts = {Error::device("busy"), Error::device("busy")};
  CameraSupervisor supervisor(camera, clock, retrySpec(500, 10000));
  ASSERT_TRUE(supervisor.start());
  clock.advanceTo(500 * kMs);
  ASSERT_TRUE(supervisor.retryDue());
  ASSERT_TRUE(supervisor.restart());
  EXPECT_EQ(supervisor.retryDelayNs(), 1000 * kMs);
  clock.advanceTo(1500 * kMs);
  ASSERT_TRUE(supervisor.retryDue());
  ASSERT_TRUE(supervisor.restart());  // the third start succeeds
  EXPECT_EQ(supervisor.state(), hal::CameraState::Starting);
  // Only streaming resets the delay: a start that succeeds may still fail
  // to deliver.
  EXPECT_EQ(supervisor.retryDelayNs(), 1000 * kMs);

  clock.advanceTo(1600 * kMs);
  supervisor.onStateChange(change(hal::CameraEvent::Streaming));
  EXPECT_EQ(supervisor.state(), hal::CameraState::Streaming);
  EXPECT_TRUE(supervisor.streamed());
  EXPECT_EQ(supervisor.retryDelayNs(), 0);
  EXPECT_EQ(supervisor.lastFrameNs(), 1600 * kMs);

  // Lost after streaming: the initial delay again, then doubling.
  clock.advanceTo(5000 * kMs);
  supervisor.onStateChange(change(hal::CameraEvent::Disconnected, "USB transfer failed"));
  EXPECT_EQ(supervisor.state(), hal::CameraState::Disconnected);
  EXPECT_EQ(supervisor.reason(), "disconnected: USB transfer failed");
  EXPECT_EQ(supervisor.retryAtNs(), 5500 * kMs);
  camera.starts = {Error::device("gone")};
  clock.advanceTo(5500 * kMs);
  ASSERT_TRUE(supervisor.retryDue());
  ASSERT_TRUE(supervisor.restart());
  EXPECT_EQ(supervisor.retryAtNs(), 6500 * kMs);
  EXPECT_EQ(supervisor.reason(), "gone");
}

TEST(FirmwareCameraSupervisor, ADisconnectStartsOverAtTheInitialDelay) {
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  camera.starts = {Error::device("a"), Error::device("b")};
  CameraSupervisor supervisor(camera, clock, retrySpec(300, 10000));
  ASSERT_TRUE(supervisor.start());
  clock.advanceTo(300 * kMs);
  ASSERT_TRUE(supervisor.retryDue());
  ASSERT_TRUE(supervisor.restart());
  EXPECT_EQ(supervisor.retryDelayNs(), 600 * kMs);
  ASSERT_EQ(clock.nowNs(), 300 * kMs);
  // A device reported lost starts over, whatever failed before: 300 ms from
  // now.
  supervisor.onStateChange(change(hal::CameraEvent::Disconnected, "unplugged"));
  EXPECT_EQ(supervisor.retryDelayNs(), 300 * kMs);
  EXPECT_EQ(supervisor.retryAtNs(), 600 * kMs);
}

TEST(FirmwareCameraSupervisor, AReconnectedCameraCancelsTheRetry) {
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  CameraSupervisor supervisor(camera, clock, retrySpec(500, 10000));
  ASSERT_TRUE(supervisor.start());
  supervisor.onStateChange(change(hal::CameraEvent::Streaming));
  supervisor.onStateChange(change(hal::CameraEvent::Disconnected, "unplugged"));
  clock.advanceTo(200 * kMs);
  supervisor.onStateChange(change(hal::CameraEvent::Reconnected));
  EXPECT_EQ(supervisor.state(), hal::CameraState::Starting);
  EXPECT_EQ(supervisor.reason(), "");
  clock.advanceTo(1000 * kMs);
  EXPECT_FALSE(supervisor.retryDue());
  EXPECT_EQ(camera.start_calls, 1);
}

TEST(FirmwareCameraSupervisor, AStallIsShownButNotRetried) {
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  CameraSupervisor supervisor(camera, clock, retrySpec(500, 10000));
  ASSERT_TRUE(supervisor.start());
  supervisor.onStateChange(change(hal::CameraEvent::Streaming));
  supervisor.onStateChange(change(hal::CameraEvent::Stalled, "no frame for 300 ms"));
  EXPECT_EQ(supervisor.state(), hal::CameraState::Stalled);
  EXPECT_EQ(supervisor.reason(), "no frame for 300 ms");
  clock.advanceTo(20000 * kMs);
  EXPECT_FALSE(supervisor.retryDue());
  // Frames again: streaming, the reason gone.
  supervisor.onStateChange(change(hal::CameraEvent::Streaming));
  EXPECT_EQ(supervisor.state(), hal::CameraState::Streaming);
  EXPECT_EQ(supervisor.reason(), "");
}

TEST(FirmwareCameraSupervisor, OnlyDeviceErrorsAreRetried) {
  for (const Error& error :
       {Error::configuration("kinect.toml:3: heigth: unknown key"),
        Error::io("camera.toml: cannot read"), Error::internal("a broken promise")}) {
    SCOPED_TRACE(error.message);
    hal::SimulatedClock clock;
    ScriptedCamera camera(clock);
    camera.starts = {error};
    CameraSupervisor supervisor(camera, clock, retrySpec(500, 10000));
    const Status started = supervisor.start();
    ASSERT_FALSE(started);
    EXPECT_EQ(started.error().kind, error.kind);
    EXPECT_EQ(started.error().message, error.message);
    EXPECT_EQ(supervisor.state(), hal::CameraState::Stopped);
    EXPECT_EQ(supervisor.reason(), error.message);
    // Nothing waits for a time: no retry is armed.
    EXPECT_FALSE(clock.nextDeadlineNs().has_value());
  }
  // The same holds for a restart after device errors.
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  camera.starts = {Error::device("busy"), Error::configuration("bad file")};
  CameraSupervisor supervisor(camera, clock, retrySpec(500, 10000));
  ASSERT_TRUE(supervisor.start());
  clock.advanceTo(500 * kMs);
  ASSERT_TRUE(supervisor.retryDue());
  const Status restarted = supervisor.restart();
  ASSERT_FALSE(restarted);
  EXPECT_EQ(restarted.error().kind, ErrorKind::Configuration);
  EXPECT_FALSE(clock.nextDeadlineNs().has_value());
}

TEST(FirmwareCameraSupervisor, AReloadTakesNewDelaysFromTheNextRetry) {
  hal::SimulatedClock clock;
  ScriptedCamera camera(clock);
  camera.starts = {Error::device("a"), Error::device("b")};
  CameraSupervisor supervisor(camera, clock, retrySpec(500, 10000));
  ASSERT_TRUE(supervisor.start());
  EXPECT_EQ(supervisor.retryAtNs(), 500 * kMs);
  supervisor.reconfigure(retrySpec(100, 700));
  clock.advanceTo(500 * kMs);
  ASSERT_TRUE(supervisor.retryDue());
  ASSERT_TRUE(supervisor.restart());
  EXPECT_EQ(supervisor.retryDelayNs(), 700 * kMs);  // 2 x 500, capped by the new 700
  supervisor.onStateChange(change(hal::CameraEvent::Disconnected, "x"));
  EXPECT_EQ(supervisor.retryDelayNs(), 100 * kMs);  // the new initial delay
}

}  // namespace
}  // namespace lenslet::firmware

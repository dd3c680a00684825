// The service's health rules without a service: the watchdog policy as a
// function of one moment (alive()), the watchdog pings on a lockstep clock
// (they stop once frames age past the limit, for a hung renderer, for
// stalled flips and for a stalled camera, and never come before READY=1),
// READY once, STATUS= text and the frame rate.

#include "firmware/health_monitor.h"

#include <algorithm>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "config/unit_config.h"
#include "firmware/notifier.h"
#include "hal/clock.h"

namespace lenslet::firmware {
namespace {

constexpr int64_t kMs = hal::kNsPerMs;

class RecordingNotifier final : public Notifier {
 public:
  RecordingNotifier(const hal::Clock& clock, std::optional<int64_t> watchdog_ns)
      : clock_(clock), watchdog_ns_(watchdog_ns) {}
  void notify(std::string_view state) override {
    messages.push_back({clock_.nowNs(), std::string(state)});
  }
  std::optional<int64_t> watchdogIntervalNs() const override { return watchdog_ns_; }

  // When `state` was sent, in ms.
  std::vector<int64_t> timesMs(std::string_view state) const {
    std::vector<int64_t> out;
    for (const auto& m : messages) {
      if (m.second == state) {
        out.push_back(m.first / kMs);
      }
    }
    return out;
  }

  std::vector<std::pair<int64_t, std::string>> messages;

 private:
  const hal::Clock& clock_;
  std::optional<int64_t> watchdog_ns_;
};

Liveness streamingAt(int64_t last_frame_ms) {
  Liveness l;
  l.camera_state = hal::CameraState::Streaming;
  l.last_camera_frame_ns = last_frame_ms * kMs;
  return l;
}

TEST(FirmwareHealth, AliveWhileTheNewestFrameIsWithinTheLimit) {
  const int64_t limit = 1000 * kMs;
  EXPECT_TRUE(alive(streamingAt(4000), 4000 * kMs, limit));
  EXPECT_TRUE(alive(streamingAt(3000), 4000 * kMs, limit));   // exactly at the limit
  EXPECT_FALSE(alive(streamingAt(3000), 4001 * kMs, limit));  // just past it
  // Starting counts the same: the start is the newest "frame".
  Liveness starting = streamingAt(0);
  starting.camera_state = hal::CameraState::Starting;
  EXPECT_TRUE(alive(starting, 1000 * kMs, limit));
  EXPECT_FALSE(alive(starting, 1001 * kMs, limit));
}

TEST(FirmwareHealth, WaitingOnPurposeIsAlive) {
  const int64_t limit = 1000 * kMs;
  Liveness retried = streamingAt(0);
  retried.camera_state = hal::CameraState::Disconnected;
  EXPECT_TRUE(alive(retried, 60000 * kMs, limit));
  Liveness frozen = streamingAt(0);
  frozen.frozen = true;
  EXPECT_TRUE(alive(frozen, 60000 * kMs, limit));
}

TEST(FirmwareHealth, AStalledCameraIsNotAlive) {
  Liveness stalled = streamingAt(4000);
  stalled.camera_state = hal::CameraState::Stalled;
  EXPECT_FALSE(alive(stalled, 4000 * kMs, 1000 * kMs));
  stalled.frozen = true;  // not even while frozen: the camera is hung
  EXPECT_FALSE(alive(stalled, 4000 * kMs, 1000 * kMs));
}

TEST(FirmwareHealth, AHungRendererIsNotAlive) {
  const int64_t limit = 1000 * kMs;
  Liveness rendering = streamingAt(5000);
  rendering.render_started_ns = 4000 * kMs;
  EXPECT_TRUE(alive(rendering, 5000 * kMs, limit));
  EXPECT_FALSE(alive(rendering, 5001 * kMs, limit));
  rendering.camera_state = hal::CameraState::Disconnected;  // no excuse for a render
  EXPECT_FALSE(alive(rendering, 5001 * kMs, limit));
}

TEST(FirmwareHealth, StalledFlipsAreNotAlive) {
  const int64_t limit = 1000 * kMs;
  Liveness flipping = streamingAt(5000);
  flipping.flip_pending = true;
  flipping.last_flip_ns = 4000 * kMs;
  EXPECT_TRUE(alive(flipping, 5000 * kMs, limit));
  EXPECT_FALSE(alive(flipping, 5001 * kMs, limit));
  flipping.flip_pending = false;  // nothing committed: nothing to wait for
  EXPECT_TRUE(alive(flipping, 5001 * kMs, limit));
  flipping.flip_pending = true;
  flipping.last_flip_ns = 0;  // the first flip is still on its way
  EXPECT_TRUE(alive(flipping, 5001 * kMs, limit));
}

// The watchdog on a lockstep clock: WatchdogSec = 400 ms, so ticks every
// 200 ms; the frame-age limit is 1000 ms. `at` gives the liveness at each
// tick (its time in ms); returns the times of the pings, in ms.
std::vector<int64_t> pingsUntil(int64_t end_ms, const std::function<Liveness(int64_t)>& at,
                                int64_t ready_ms = 0) {
  hal::SimulatedClock clock;
  RecordingNotifier notifier(clock, 400 * kMs);
  ServiceSpec spec;
  spec.watchdog_frame_age_ms = 1000;
  HealthMonitor health(clock, notifier, spec);
  health.startWatchdog();
  bool ready = false;
  for (int64_t t = 0; t <= end_ms; t += 100) {
    clock.advanceTo(t * kMs);
    if (!ready && t >= ready_ms) {
      health.sendReadyIfUp(true, true, StatusSnapshot{});
      ready = true;
    }
    health.onWatchdogTimer(at(t));
  }
  EXPECT_EQ(health.watchdogPings(), notifier.timesMs("WATCHDOG=1").size());
  return notifier.timesMs("WATCHDOG=1");
}

std::vector<int64_t> everyTick(int64_t from_ms, int64_t to_ms) {
  std::vector<int64_t> out;
  for (int64_t t = from_ms; t <= to_ms; t += 200) {
    out.push_back(t);
  }
  return out;
}

TEST(FirmwareHealth, PingsStopWhenFramesAgePastTheLimit) {
  // Frames until 1000 ms, then none: pings until 2000 ms (age 1000 ms).
  const auto pings =
      pingsUntil(3000, [](int64_t t) { return streamingAt(std::min<int64_t>(t, 1000)); });
  EXPECT_EQ(pings, everyTick(200, 2000));
}

TEST(FirmwareHealth, PingsComeOnlyAfterReady) {
  const auto pings = pingsUntil(
      1000, [](int64_t t) { return streamingAt(t); }, 500);
  EXPECT_EQ(pings, everyTick(600, 1000));
}

TEST(FirmwareHealth, AHungRendererStopsThePings) {
  // Frames keep coming, but the render begun at 1000 ms never finishes.
  const auto pings = pingsUntil(3000, [](int64_t t) {
    Liveness l = streamingAt(t);
    if (t >= 1000) {
      l.render_started_ns = 1000 * kMs;
    }
    return l;
  });
  EXPECT_EQ(pings, everyTick(200, 2000));
}

TEST(FirmwareHealth, AStalledCameraStopsThePingsWhileItLasts) {
  const auto pings = pingsUntil(3000, [](int64_t t) {
    Liveness l = streamingAt(t);
    if (t >= 1000 && t < 2000) {
      l.camera_state = hal::CameraState::Stalled;
    }
    return l;
  });
  std::vector<int64_t> expected = everyTick(200, 800);
  for (int64_t t : everyTick(2000, 3000)) {
    expected.push_back(t);
  }
  EXPECT_EQ(pings, expected);
}

TEST(FirmwareHealth, NoWatchdogNoPings) {
  hal::SimulatedClock clock;
  RecordingNotifier notifier(clock, std::nullopt);
  HealthMonitor health(clock, notifier, ServiceSpec{});
  health.startWatchdog();
  EXPECT_FALSE(clock.nextDeadlineNs().has_value());  // nothing armed
  health.sendReadyIfUp(true, true, StatusSnapshot{});
  clock.advanceTo(5000 * kMs);
  health.onWatchdogTimer(streamingAt(5000));
  EXPECT_EQ(health.watchdogPings(), 0u);
}

TEST(FirmwareHealth, ReadyOnceWhenTheDisplayIsUpAndTheCameraStreamed) {
  hal::SimulatedClock clock;
  RecordingNotifier notifier(clock, std::nullopt);
  HealthMonitor health(clock, notifier, ServiceSpec{});
  health.sendReadyIfUp(true, false, StatusSnapshot{});
  health.sendReadyIfUp(false, true, StatusSnapshot{});
  EXPECT_FALSE(health.readySent());
  EXPECT_TRUE(notifier.messages.empty());
  health.sendReadyIfUp(true, true, StatusSnapshot{});
  health.sendReadyIfUp(true, true, StatusSnapshot{});
  EXPECT_TRUE(health.readySent());
  ASSERT_EQ(notifier.messages.size(), 1u);
  EXPECT_EQ(notifier.messages[0].second, "READY=1\nSTATUS=running");
}

StatusSnapshot middlePreset() {
  StatusSnapshot s;
  s.preset_index = 1;
  s.preset_count = 3;
  s.preset_name = "middle";
  s.preset_depth_mm = 43.0;
  s.method = ModelMethod::Polygon;
  s.fps = 9.96;
  s.camera_state = hal::CameraState::Streaming;
  return s;
}

TEST(FirmwareHealth, StatusNotificationText) {
  StatusSnapshot s = middlePreset();
  EXPECT_EQ(statusNotification(s, true),
            "STATUS=middle 43 mm, polygon, 10.0 fps, camera streaming");
  // Before READY=1 the start is extended by 20 s (2 x 10 s, in microseconds).
  EXPECT_EQ(statusNotification(s, false),
            "STATUS=middle 43 mm, polygon, 10.0 fps, camera streaming\n"
            "EXTEND_TIMEOUT_USEC=20000000");
  s.preset_name = "near";
  s.preset_depth_mm = 32.5;
  s.method = ModelMethod::Points;
  s.fps = 0;
  s.camera_state = hal::CameraState::Disconnected;
  s.display_fault = "display: unplugged";
  s.render_fault = "render: not in STATUS=";
  EXPECT_EQ(statusNotification(s, true),
            "STATUS=near 32.5 mm, point cloud, 0.0 fps, camera disconnected, display: unplugged");
}

TEST(FirmwareHealth, FrameRateOverEachStatusInterval) {
  hal::SimulatedClock clock;
  RecordingNotifier notifier(clock, std::nullopt);
  HealthMonitor health(clock, notifier, ServiceSpec{});
  health.measureFrameRate(0);
  EXPECT_EQ(health.fps(), 0.0);
  clock.advanceTo(1000 * kMs);
  health.measureFrameRate(10);
  EXPECT_DOUBLE_EQ(health.fps(), 10.0);
  clock.advanceTo(1500 * kMs);
  health.measureFrameRate(25);
  EXPECT_DOUBLE_EQ(health.fps(), 30.0);  // 15 frames in 0.5 s
  health.measureFrameRate(30);           // no time has passed: the rate stays
  EXPECT_DOUBLE_EQ(health.fps(), 30.0);
}

TEST(FirmwareHealth, CountersAreDueOnceAMinute) {
  hal::SimulatedClock clock;
  RecordingNotifier notifier(clock, std::nullopt);
  HealthMonitor health(clock, notifier, ServiceSpec{});
  EXPECT_FALSE(health.countersDue());
  clock.advanceTo(59999 * kMs);
  EXPECT_FALSE(health.countersDue());
  clock.advanceTo(60000 * kMs);
  EXPECT_TRUE(health.countersDue());
  EXPECT_FALSE(health.countersDue());
  clock.advanceTo(119999 * kMs);
  EXPECT_FALSE(health.countersDue());
  clock.advanceTo(120000 * kMs);
  EXPECT_TRUE(health.countersDue());
}

TEST(FirmwareHealth, CountersLineNamesEveryCounter) {
  hal::CameraStats camera;
  camera.received = 1;
  camera.dropped_in_mailbox = 2;
  camera.frames_missing = 3;
  camera.sequence_gaps = 4;
  camera.stalls = 5;
  camera.disconnects = 6;
  RenderWorkerStats render{8, 9, 10};
  hal::DisplayStats display;
  display.flips = 11;
  display.replaced = 12;
  display.commit_failures = 13;
  EXPECT_EQ(countersLine(camera, 7, render, display),
            "counters: camera 1 received, 2 dropped (consumer slow), 3 missing in 4 gaps, 5 "
            "stalls, 6 disconnects, 7 held back while frozen; render 8 done, 9 replaced, 10 "
            "failed; display 11 flips, 12 replaced, 13 commit failures");
  EXPECT_EQ(countersLine(camera, 7, render, display, "v4l2 14 paired"),
            countersLine(camera, 7, render, display) + "; v4l2 14 paired");
}

}  // namespace
}  // namespace lenslet::firmware

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/unique_fd.h"
#include "sim/hal/frame_generator.h"
#include "sim/hal/plane_generator.h"
#include "sim/hal/sim_backends.h"
#include "sim/hal/sim_camera.h"

namespace lenslet::sim {
namespace {

using hal::CameraEvent;
using hal::CameraMessage;
using hal::CameraStateChange;
using hal::kNsPerMs;

constexpr int64_t kStallTimeout = 200 * kNsPerMs;

// toml::parse overloads on the source name's type; name the one we mean.
toml::table parseToml(std::string_view text, std::string source) {
  return toml::parse(text, std::move(source));
}

int64_t slotTime(uint64_t k) {
  return std::llround(static_cast<double>(k + 1) * 1e9 / 30.0);
}

std::unique_ptr<PlaneFrameGenerator> smallPlane() {
  PlaneSpec spec;
  spec.width = 32;
  spec.height = 24;
  spec.depth_mm = 1000.0;
  spec.step_mm = 1.0;
  return std::make_unique<PlaneFrameGenerator>(spec);
}

std::unique_ptr<SimCamera> makeCamera(hal::Clock& clock, std::vector<CameraFault> faults = {}) {
  SimCameraOptions options;
  options.camera.stall_timeout_ns = kStallTimeout;
  options.faults = std::move(faults);
  return std::make_unique<SimCamera>(clock, smallPlane(), options);
}

// What a consumer sees, in order: "F<sequence>" for a frame, the event name
// for a state change.
struct Seen {
  std::vector<std::string> log;
  std::vector<RgbdFrame> frames;
  std::vector<CameraStateChange> changes;
};

// Drains the camera the way the event loop will: take() until nullopt.
void drain(hal::DepthCamera& camera, Seen& seen) {
  while (std::optional<CameraMessage> m = camera.take()) {
    if (auto* frame = std::get_if<RgbdFrame>(&*m)) {
      seen.log.push_back(std::string("F").append(std::to_string(frame->sequence)));
      seen.frames.push_back(*frame);
    } else {
      const auto& change = std::get<CameraStateChange>(*m);
      seen.log.push_back(hal::toString(change.event));
      seen.changes.push_back(change);
    }
  }
  EXPECT_FALSE(hal::isReadable(camera.eventFd()));
}

// Steps the clock 1 ms at a time (a consumer that keeps up) up to t.
void followTo(hal::SimulatedClock& clock, hal::DepthCamera& camera, Seen& seen, int64_t t) {
  while (clock.nowNs() < t) {
    clock.advanceTo(std::min(t, clock.nowNs() + kNsPerMs));
    if (hal::isReadable(camera.eventFd())) {
      drain(camera, seen);
    }
  }
}

TEST(SimHalCamera, FramesArriveAtThirtyHertzWithIncreasingSequence) {
  hal::SimulatedClock clock(5 * hal::kNsPerSecond);
  const int64_t t0 = clock.nowNs();
  auto camera = makeCamera(clock);
  ASSERT_TRUE(camera->start().ok());
  EXPECT_FALSE(hal::isReadable(camera->eventFd()));
  PlaneFrameGenerator reference(smallPlane()->spec());
  for (uint64_t k = 0; k < 10; ++k) {
    clock.advanceTo(t0 + slotTime(k) - 1);
    EXPECT_FALSE(hal::isReadable(camera->eventFd())) << "frame " << k << " early";
    clock.advanceTo(t0 + slotTime(k));
    ASSERT_TRUE(hal::isReadable(camera->eventFd())) << "frame " << k;
    Seen seen;
    drain(*camera, seen);
    ASSERT_EQ(seen.frames.size(), 1u);
    const RgbdFrame& frame = seen.frames[0];
    EXPECT_EQ(frame.sequence, k);
    EXPECT_EQ(frame.timestamp_ns, t0 + slotTime(k));
    EXPECT_FLOAT_EQ(frame.depth_mm.at<float>(12, 16), static_cast<float>(reference.depthOf(k)));
    EXPECT_EQ(frame.color.at<cv::Vec3b>(0, 0)[0], k);
    if (k == 0) {
      EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0"}));
    }
  }
  EXPECT_EQ(slotTime(0), 33'333'333);
  EXPECT_EQ(slotTime(2), 100'000'000);
  const hal::CameraStats stats = camera->stats();
  EXPECT_EQ(stats.delivered, 10u);
  EXPECT_EQ(stats.dropped_in_mailbox, 0u);
  EXPECT_EQ(stats.sequence_gaps, 0u);
}

TEST(SimHalCamera, SlowConsumerGetsOnlyTheNewestFrame) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock);
  ASSERT_TRUE(camera->start().ok());
  clock.advanceTo(hal::kNsPerSecond);  // 30 frames, nobody taking
  Seen seen;
  drain(*camera, seen);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F29"}));
  EXPECT_EQ(seen.frames.at(0).timestamp_ns, slotTime(29));
  const hal::CameraStats stats = camera->stats();
  EXPECT_EQ(stats.received, 30u);
  EXPECT_EQ(stats.delivered, 1u);
  EXPECT_EQ(stats.dropped_in_mailbox, 29u);
  EXPECT_EQ(stats.sequence_gaps, 0u);  // the device lost nothing
  EXPECT_EQ(stats.stalls, 0u);
}

TEST(SimHalCamera, StallShowsAsStalledThenStreamingAgain) {
  hal::SimulatedClock clock;
  // Slots at 33.3 and 66.7 ms deliver; 100 .. 599.9 ms nothing; 600 ms resumes.
  auto camera = makeCamera(clock, {{CameraFaultKind::Stall, 100 * kNsPerMs, 500 * kNsPerMs, 1}});
  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  const int64_t stall_at = slotTime(1) + kStallTimeout;
  followTo(clock, *camera, seen, stall_at - 1);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1"}));
  clock.advanceTo(stall_at);
  ASSERT_TRUE(hal::isReadable(camera->eventFd()));  // the stall timer, no frame
  drain(*camera, seen);
  ASSERT_EQ(seen.changes.size(), 2u);
  EXPECT_EQ(seen.changes[1].event, CameraEvent::Stalled);
  EXPECT_EQ(seen.changes[1].timestamp_ns, stall_at);
  EXPECT_EQ(camera->state(), hal::CameraState::Stalled);
  followTo(clock, *camera, seen, 690 * kNsPerMs);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1", "stalled", "streaming",
                                                "F2", "F3", "F4"}));
  EXPECT_EQ(seen.frames[2].timestamp_ns, 600 * kNsPerMs);  // slot 17
  EXPECT_EQ(camera->stats().stalls, 1u);
  EXPECT_EQ(camera->stats().sequence_gaps, 0u);  // a stalled device captures nothing
}

TEST(SimHalCamera, StallIsReportedEvenIfTheConsumerLooksLate) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock, {{CameraFaultKind::Stall, 100 * kNsPerMs, 500 * kNsPerMs, 1}});
  ASSERT_TRUE(camera->start().ok());
  clock.advanceTo(690 * kNsPerMs);  // one big step over the whole stall
  Seen seen;
  drain(*camera, seen);
  // Stalled, Streaming and only the newest frame: nothing about the stall is lost.
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "stalled", "streaming", "F4"}));
  EXPECT_EQ(seen.changes[1].timestamp_ns, slotTime(1) + kStallTimeout);
}

TEST(SimHalCamera, RepeatShowsTheSameSequenceTwice) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock, {{CameraFaultKind::Repeat, 100 * kNsPerMs, 0, 1}});
  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  followTo(clock, *camera, seen, slotTime(4));
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1", "F1", "F2", "F3"}));
  const RgbdFrame& original = seen.frames[1];
  const RgbdFrame& repeat = seen.frames[2];
  EXPECT_EQ(repeat.timestamp_ns, original.timestamp_ns);
  EXPECT_EQ(cv::norm(repeat.depth_mm, original.depth_mm, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(repeat.color, original.color, cv::NORM_INF), 0.0);
  EXPECT_NE(repeat.depth_mm.data, original.depth_mm.data);  // a copy, not the same buffer
  EXPECT_EQ(camera->stats().repeated, 1u);
  EXPECT_EQ(camera->stats().sequence_gaps, 0u);
}

TEST(SimHalCamera, DropShowsAsASequenceGap) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock, {{CameraFaultKind::Drop, 100 * kNsPerMs, 0, 2}});
  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  followTo(clock, *camera, seen, slotTime(5));
  // Slots 2 and 3 (100 and 133 ms) lose frames 2 and 3.
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1", "F4", "F5"}));
  EXPECT_EQ(seen.frames[2].timestamp_ns, slotTime(4));
  const hal::CameraStats stats = camera->stats();
  EXPECT_EQ(stats.sequence_gaps, 1u);
  EXPECT_EQ(stats.frames_missing, 2u);
  EXPECT_EQ(stats.stalls, 0u);
}

TEST(SimHalCamera, DisconnectShowsAsDisconnectedThenReconnectedAndFramesResume) {
  hal::SimulatedClock clock;
  auto camera =
      makeCamera(clock, {{CameraFaultKind::Disconnect, 90 * kNsPerMs, 310 * kNsPerMs, 1}});
  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  followTo(clock, *camera, seen, 90 * kNsPerMs - 1);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1"}));
  clock.advanceTo(90 * kNsPerMs);
  drain(*camera, seen);
  ASSERT_EQ(seen.changes.back().event, CameraEvent::Disconnected);
  EXPECT_EQ(seen.changes.back().timestamp_ns, 90 * kNsPerMs);
  EXPECT_EQ(seen.changes.back().reason, "simulated USB disconnect");
  EXPECT_EQ(camera->state(), hal::CameraState::Disconnected);
  // 310 ms without frames is longer than the stall timeout: no Stalled while disconnected.
  followTo(clock, *camera, seen, 400 * kNsPerMs - 1);
  EXPECT_EQ(seen.log.size(), 4u);
  clock.advanceTo(400 * kNsPerMs);  // reconnect; slot 11 is at 400 ms too
  drain(*camera, seen);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1", "disconnected",
                                                "reconnected", "streaming", "F2"}));
  ASSERT_EQ(seen.changes.size(), 4u);
  EXPECT_EQ(seen.changes[2].event, CameraEvent::Reconnected);
  EXPECT_EQ(seen.changes[2].timestamp_ns, 400 * kNsPerMs);
  EXPECT_EQ(seen.frames[2].timestamp_ns, slotTime(11));
  EXPECT_EQ(slotTime(11), 400 * kNsPerMs);
  followTo(clock, *camera, seen, slotTime(12));
  EXPECT_EQ(seen.log.back(), "F3");
  const hal::CameraStats stats = camera->stats();
  EXPECT_EQ(stats.disconnects, 1u);
  EXPECT_EQ(stats.stalls, 0u);
  EXPECT_EQ(stats.sequence_gaps, 0u);
}

TEST(SimHalCamera, NoFramesAfterStartShowsAsStalled) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock, {{CameraFaultKind::Stall, 0, hal::kNsPerSecond, 1}});
  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  followTo(clock, *camera, seen, kStallTimeout - 1);
  EXPECT_TRUE(seen.log.empty());
  clock.advanceTo(kStallTimeout);
  drain(*camera, seen);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"stalled"}));
}

TEST(SimHalCamera, FaultInjectedWhileRunningTakesEffect) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock);
  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  followTo(clock, *camera, seen, slotTime(1));
  camera->injectFault({CameraFaultKind::Drop, 0, 0, 1});
  followTo(clock, *camera, seen, slotTime(3));
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1", "F3"}));
  EXPECT_THROW(camera->injectFault({CameraFaultKind::Stall, 0, 0, 1}), std::invalid_argument);
}

TEST(SimHalCamera, StopDiscardsAndRestartBeginsAgain) {
  hal::SimulatedClock clock;
  auto camera = makeCamera(clock, {{CameraFaultKind::Drop, 0, 0, 1}});
  ASSERT_TRUE(camera->start().ok());
  clock.advanceTo(slotTime(2));
  camera->stop();
  EXPECT_FALSE(camera->running());
  EXPECT_FALSE(camera->take().has_value());
  EXPECT_FALSE(hal::isReadable(camera->eventFd()));
  clock.advanceTo(hal::kNsPerSecond);
  EXPECT_FALSE(hal::isReadable(camera->eventFd()));  // nothing while stopped, no stall either
  EXPECT_EQ(clock.waiterCount(), 0);                 // its thread is gone

  ASSERT_TRUE(camera->start().ok());
  Seen seen;
  followTo(clock, *camera, seen, hal::kNsPerSecond + slotTime(1));
  // Sequences start again at 0, and the drop fault replays (slot 0 lost).
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F1"}));
  EXPECT_EQ(seen.frames[0].timestamp_ns, hal::kNsPerSecond + slotTime(1));
  EXPECT_THROW(static_cast<void>(camera->start()), std::logic_error);
}

class ThrowingGenerator final : public FrameGenerator {
 public:
  RgbdFrame generate(int64_t, uint64_t sequence) override {
    if (sequence == 1) {
      throw std::runtime_error("out of rays");
    }
    return PlaneFrameGenerator(PlaneSpec{8, 8, 1000.0, 0.0, 1}).generate(0, sequence);
  }
};

TEST(SimHalCamera, FailingGeneratorShowsAsDisconnected) {
  hal::SimulatedClock clock;
  SimCamera camera(clock, std::make_unique<ThrowingGenerator>());
  ASSERT_TRUE(camera.start().ok());
  clock.advanceTo(hal::kNsPerSecond);
  Seen seen;
  drain(camera, seen);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "disconnected"}));
  EXPECT_EQ(seen.changes.back().reason, "frame generator failed: out of rays");
}

TEST(SimHalCamera, FaultsComeFromTheSettingsTable) {
  registerSimBackends();
  hal::SimulatedClock clock;
  const toml::table root = parseToml(R"(
[camera.sim]
fps = 30
stall_timeout_ms = 200
faults = [
  { kind = "drop", at_ms = 100, count = 2 },
  { kind = "repeat", at_ms = 200 },
]
[camera.sim.plane]
width = 16
height = 12
)",
                                     "sim.toml");
  const hal::BackendContext ctx{
      clock, root["camera"]["sim"].as_table(), "sim.toml", "camera.sim", {}};
  Result<std::unique_ptr<hal::DepthCamera>> made = hal::createCamera("sim", ctx);
  ASSERT_TRUE(made.ok()) << made.error().message;
  hal::DepthCamera& camera = **made;
  ASSERT_TRUE(camera.start().ok());
  Seen seen;
  followTo(clock, camera, seen, slotTime(7));
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F1", "F4", "F4", "F5", "F6"}));
  EXPECT_EQ(seen.frames[0].depth_mm.cols, 16);
  EXPECT_EQ(camera.options().stall_timeout_ns, 200 * kNsPerMs);
}

}  // namespace
}  // namespace lenslet::sim

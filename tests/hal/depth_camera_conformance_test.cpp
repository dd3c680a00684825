// What every DepthCamera backend must do (hal/include/hal/depth_camera.h),
// run over each one: the simulator's camera, the replay of a recording, and
// V4L2 over the fake device nodes. What only one backend has (fault
// injection, pacing, format negotiation) stays in that backend's own tests.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <poll.h>
#include <unistd.h>

#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/replay/recording_reader.h"
#include "hal/replay/recording_writer.h"
#include "hal/replay/replay_camera.h"
#include "hal/unique_fd.h"
#include "hal/v4l2/v4l2_camera.h"
#include "hal/v4l2/v4l2_pixels.h"
#include "sim/hal/plane_generator.h"
#include "sim/hal/sim_camera.h"
#include "tests/support/fake_v4l2_device.h"

namespace lenslet::hal {
namespace {

namespace fs = std::filesystem;

// A camera of one backend, and the means to make its device send a frame.
class CameraRig {
 public:
  virtual ~CameraRig() = default;
  virtual DepthCamera& camera() = 0;
  // The sizes its frames have.
  virtual cv::Size depthSize() const = 0;
  virtual cv::Size colorSize() const = 0;

  Status start() {
    sent_ = 0;
    startedAt();
    return camera().start();
  }
  // The device sends its next frame (on a lockstep clock: the clock moves
  // to the moment it is due).
  void sendFrame() { send(sent_++); }

 protected:
  virtual void startedAt() {}
  virtual void send(uint64_t k) = 0;

 private:
  uint64_t sent_ = 0;
};

// --- the simulator -----------------------------------------------------------

class SimRig final : public CameraRig {
 public:
  SimRig() {
    sim::PlaneSpec spec;
    spec.width = kW;
    spec.height = kH;
    spec.depth_mm = 1000.0;
    camera_ =
        std::make_unique<sim::SimCamera>(clock_, std::make_unique<sim::PlaneFrameGenerator>(spec));
  }
  DepthCamera& camera() override { return *camera_; }
  cv::Size depthSize() const override { return {kW, kH}; }
  cv::Size colorSize() const override { return {kW, kH}; }

 private:
  static constexpr int kW = 32;
  static constexpr int kH = 24;
  void startedAt() override { t0_ = clock_.nowNs(); }
  void send(uint64_t k) override { clock_.advanceTo(t0_ + camera_->slotOffsetNs(k)); }
  SimulatedClock clock_{kNsPerSecond};
  int64_t t0_ = 0;
  std::unique_ptr<sim::SimCamera> camera_;
};

// --- a replayed recording ----------------------------------------------------

class ReplayRig final : public CameraRig {
 public:
  ReplayRig() {
    folder_ =
        fs::temp_directory_path() / ("lenslet_camera_conformance_" + std::to_string(::getpid()));
    fs::remove_all(folder_);
    Result<replay::RecordingWriter> writer = replay::RecordingWriter::create(folder_);
    EXPECT_TRUE(writer.ok()) << writer.error().message;
    for (uint64_t k = 0; writer.ok() && k < kFrames; ++k) {
      RgbdFrame frame;
      frame.camera.depth = Intrinsics{kW, kH, 10, 10, 7.5, 4.5, {}};
      frame.camera.color = frame.camera.depth;
      frame.sequence = k;
      frame.timestamp_ns = static_cast<int64_t>(k) * 33 * kNsPerMs;
      frame.depth_mm = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(1000.0 + static_cast<double>(k)));
      frame.color = cv::Mat(kH, kW, CV_8UC3, cv::Scalar(static_cast<double>(k), 100, 200));
      const Status s = writer->append(frame);
      EXPECT_TRUE(s.ok()) << s.error().message;
    }
    Result<replay::RecordingReader> reader = replay::RecordingReader::open(folder_);
    EXPECT_TRUE(reader.ok()) << reader.error().message;
    if (reader) {
      camera_ = std::make_unique<replay::ReplayCamera>(clock_, std::move(reader).value());
    }
  }
  ~ReplayRig() override {
    camera_.reset();
    fs::remove_all(folder_);
  }
  DepthCamera& camera() override { return *camera_; }
  cv::Size depthSize() const override { return {kW, kH}; }
  cv::Size colorSize() const override { return {kW, kH}; }

 private:
  static constexpr int kW = 16;
  static constexpr int kH = 10;
  static constexpr uint64_t kFrames = 4;
  void startedAt() override { t0_ = clock_.nowNs(); }
  void send(uint64_t k) override {
    clock_.advanceTo(t0_ + camera_->offsetNs(k / kFrames, static_cast<size_t>(k % kFrames)));
  }
  fs::path folder_;
  SimulatedClock clock_{kNsPerSecond};
  int64_t t0_ = 0;
  std::unique_ptr<replay::ReplayCamera> camera_;
};

// --- V4L2 over the fake nodes ------------------------------------------------

class V4l2Rig final : public CameraRig {
 public:
  V4l2Rig() {
    using v4l2::FrameSizeRange;
    std::vector<test::FakeFormat> depth_formats(1);
    depth_formats[0].desc.pixelformat = v4l2::kPixZ16;
    depth_formats[0].desc.description = "16-bit Depth";
    depth_formats[0].sizes = {FrameSizeRange{kW, kW, 1, kH, kH, 1}};
    std::vector<test::FakeFormat> color_formats(1);
    color_formats[0].desc.pixelformat = v4l2::kPixRgb24;
    color_formats[0].desc.description = "24-bit RGB 8-8-8";
    color_formats[0].sizes = {FrameSizeRange{kW, kW, 1, kH, kH, 1}};
    auto depth = std::make_unique<test::FakeV4l2Device>("/dev/fake-depth", std::move(depth_formats),
                                                        "Fake depth");
    auto color = std::make_unique<test::FakeV4l2Device>("/dev/fake-color", std::move(color_formats),
                                                        "Fake colour");
    depth_ = depth.get();
    color_ = color.get();
    CameraModel model;
    model.depth = Intrinsics{static_cast<int>(kW), static_cast<int>(kH), 10, 10, 3.5, 2.5, {}};
    model.color = model.depth;
    v4l2::V4l2CameraOptions options;
    options.depth = v4l2::FormatRequest{"depth", v4l2::kPixZ16, kW, kH, 30.0};
    options.color = v4l2::FormatRequest{"colour", v4l2::kPixRgb24, kW, kH, 30.0};
    options.camera.stall_timeout_ns = 30 * kNsPerSecond;  // no stalls here
    camera_ = std::make_unique<v4l2::V4l2Camera>(clock_, std::move(depth), std::move(color), model,
                                                 options);
  }
  DepthCamera& camera() override { return *camera_; }
  cv::Size depthSize() const override { return {kW, kH}; }
  cv::Size colorSize() const override { return {kW, kH}; }

 private:
  static constexpr uint32_t kW = 8;
  static constexpr uint32_t kH = 6;
  void startedAt() override { base_ns_ = clock_.nowNs(); }
  void send(uint64_t k) override {
    const int64_t t = base_ns_ + static_cast<int64_t>(k + 1) * 33 * kNsPerMs;
    const v4l2::PixFormat d = *depth_->currentFormat();
    const v4l2::PixFormat c = *color_->currentFormat();
    std::vector<uint8_t> depth_bytes(d.bytesperline * d.height, 0);
    for (uint32_t r = 0; r < d.height; ++r) {
      for (uint32_t x = 0; x < d.width; ++x) {
        depth_bytes[r * d.bytesperline + 2 * x] = 0xe8;  // 1000 mm
        depth_bytes[r * d.bytesperline + 2 * x + 1] = 0x03;
      }
    }
    EXPECT_TRUE(depth_->pushFrame(depth_bytes, t));
    EXPECT_TRUE(color_->pushFrame(std::vector<uint8_t>(c.bytesperline * c.height, 90), t));
  }
  SteadyClock clock_;
  int64_t base_ns_ = 0;
  test::FakeV4l2Device* depth_ = nullptr;
  test::FakeV4l2Device* color_ = nullptr;
  std::unique_ptr<v4l2::V4l2Camera> camera_;
};

// --- the suite ---------------------------------------------------------------

struct CameraBackend {
  std::string name;
  std::function<std::unique_ptr<CameraRig>()> make;
};

// What a consumer saw, in order: "F" for a frame, the event name for a
// state change.
struct Seen {
  std::vector<std::string> log;
  std::vector<RgbdFrame> frames;
};

void drain(DepthCamera& camera, Seen& seen) {
  while (std::optional<CameraMessage> m = camera.take()) {
    if (auto* frame = std::get_if<RgbdFrame>(&*m)) {
      seen.log.emplace_back("F");
      seen.frames.push_back(*frame);
    } else {
      seen.log.emplace_back(toString(std::get<CameraStateChange>(*m).event));
    }
  }
}

// Follows the camera like the event loop until `done` (false after 5 s:
// the backends with a thread of their own deliver within milliseconds).
bool waitUntil(DepthCamera& camera, Seen& seen, const std::function<bool()>& done) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  drain(camera, seen);
  while (!done()) {
    if (std::chrono::steady_clock::now() > give_up) {
      return false;
    }
    pollfd p{camera.eventFd(), POLLIN, 0};
    (void)::poll(&p, 1, 5);
    drain(camera, seen);
  }
  return true;
}

class HalDepthCameraConformance : public ::testing::TestWithParam<CameraBackend> {
 protected:
  void SetUp() override { rig_ = GetParam().make(); }
  DepthCamera& camera() { return rig_->camera(); }
  // Sends one frame and waits until it is taken.
  void sendAndTake(Seen& seen) {
    const size_t before = seen.frames.size();
    rig_->sendFrame();
    ASSERT_TRUE(waitUntil(camera(), seen, [&] { return seen.frames.size() > before; }))
        << "no frame came";
  }
  std::unique_ptr<CameraRig> rig_;
};

TEST_P(HalDepthCameraConformance, StoppedItHasNothingToTake) {
  EXPECT_FALSE(camera().running());
  EXPECT_EQ(camera().state(), CameraState::Stopped);
  EXPECT_FALSE(camera().take().has_value());
}

TEST_P(HalDepthCameraConformance, StreamingComesFirstThenFramesInOrderOfTheModelsSize) {
  ASSERT_TRUE(rig_->start().ok());
  EXPECT_TRUE(camera().running());
  Seen seen;
  for (int k = 0; k < 3; ++k) {
    sendAndTake(seen);
  }
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F", "F", "F"}));
  ASSERT_EQ(seen.frames.size(), 3u);
  for (size_t i = 0; i < seen.frames.size(); ++i) {
    const RgbdFrame& f = seen.frames[i];
    EXPECT_EQ(f.depth_mm.type(), CV_32FC1) << i;
    EXPECT_EQ(f.depth_mm.size(), rig_->depthSize()) << i;
    EXPECT_EQ(f.color.type(), CV_8UC3) << i;
    EXPECT_EQ(f.color.size(), rig_->colorSize()) << i;
    EXPECT_EQ(f.camera.depth.width, rig_->depthSize().width) << i;
    EXPECT_EQ(f.camera.color.height, rig_->colorSize().height) << i;
    if (i > 0) {
      EXPECT_EQ(f.sequence, seen.frames[i - 1].sequence + 1) << i;
      EXPECT_GT(f.timestamp_ns, seen.frames[i - 1].timestamp_ns) << i;
    }
  }
  EXPECT_EQ(camera().state(), CameraState::Streaming);
  const CameraStats stats = camera().stats();
  EXPECT_EQ(stats.delivered, 3u);
  EXPECT_EQ(stats.sequence_gaps, 0u);
  EXPECT_EQ(stats.dropped_in_mailbox, 0u);
}

TEST_P(HalDepthCameraConformance, StartingTwiceIsAProgrammingError) {
  ASSERT_TRUE(rig_->start().ok());
  EXPECT_THROW(static_cast<void>(camera().start()), std::logic_error);
  camera().stop();
  EXPECT_FALSE(camera().running());
}

TEST_P(HalDepthCameraConformance, StopDiscardsWhatWasNotTakenAndAStartStreamsAgain) {
  ASSERT_TRUE(rig_->start().ok());
  rig_->sendFrame();
  Seen ignored;
  ASSERT_TRUE(waitUntil(camera(), ignored, [&] { return camera().stats().received > 0; }) ||
              !ignored.frames.empty());
  camera().stop();
  EXPECT_FALSE(camera().running());
  EXPECT_EQ(camera().state(), CameraState::Stopped);
  EXPECT_FALSE(camera().take().has_value());
  EXPECT_FALSE(isReadable(camera().eventFd()));

  ASSERT_TRUE(rig_->start().ok());
  Seen seen;
  sendAndTake(seen);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F"}));
}

std::string backendName(const ::testing::TestParamInfo<CameraBackend>& param) {
  return param.param.name;
}

INSTANTIATE_TEST_SUITE_P(
    EveryBackend, HalDepthCameraConformance,
    ::testing::Values(
        CameraBackend{"Sim", [] { return std::unique_ptr<CameraRig>(new SimRig); }},
        CameraBackend{"Replay", [] { return std::unique_ptr<CameraRig>(new ReplayRig); }},
        CameraBackend{"V4l2", [] { return std::unique_ptr<CameraRig>(new V4l2Rig); }}),
    backendName);

}  // namespace
}  // namespace lenslet::hal

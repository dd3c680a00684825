#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "hal/clock.h"
#include "hal/display.h"
#include "hal/unique_fd.h"
#include "sim/hal/sim_display.h"

namespace lenslet::sim {
namespace {

constexpr int kW = 64;
constexpr int kH = 36;

int64_t vblank(int64_t k) {
  return std::llround(static_cast<double>(k) * 1e9 / 60.0);
}

cv::Mat panel(int value) {
  return cv::Mat(kH, kW, CV_8UC3, cv::Scalar(value, value / 2, 255 - value));
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

SimDisplayOptions smallOptions() {
  SimDisplayOptions options;
  options.width = kW;
  options.height = kH;
  return options;
}

// A display whose mode is set at t = 0, so vblank k is at k / 60 s.
struct Rig {
  explicit Rig(SimDisplayOptions options = smallOptions()) : display(clock, std::move(options)) {
    const Status status = display.setMode(display.modes().front());
    EXPECT_TRUE(status.ok());
  }
  hal::SimulatedClock clock;
  SimDisplay display;
};

TEST(SimHalDisplay, OffersTheConfiguredModeAsPreferred) {
  hal::SimulatedClock clock;
  SimDisplay display(clock);
  const std::vector<hal::DisplayMode> modes = display.modes();
  ASSERT_EQ(modes.size(), 3u);
  EXPECT_EQ(modes[0].width, 3840);
  EXPECT_EQ(modes[0].height, 2160);
  EXPECT_DOUBLE_EQ(modes[0].refresh_hz, 60.0);
  EXPECT_TRUE(modes[0].preferred);
  EXPECT_FALSE(modes[1].preferred);
  const Status bad = display.setMode({1234, 567, 60.0, "", false});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("no mode 1234x567@60; offered: 3840x2160@60 (preferred), "
                                     "1920x1080@60, 1280x720@60"),
            std::string::npos)
      << bad.error().message;
  EXPECT_FALSE(display.currentMode().has_value());
  EXPECT_THROW(static_cast<void>(display.present(panel(1), 1)), std::logic_error);
}

TEST(SimHalDisplay, FlipCompletesAtTheNextVblank) {
  Rig rig;
  rig.clock.advanceTo(5'000'000);
  ASSERT_TRUE(rig.display.present(panel(10), 7).ok());
  EXPECT_TRUE(rig.display.flipPending());
  rig.clock.advanceTo(vblank(1) - 1);
  EXPECT_FALSE(hal::isReadable(rig.display.eventFd()));
  EXPECT_FALSE(rig.display.takeFlip().has_value());
  EXPECT_TRUE(rig.display.lastFrame().empty());
  rig.clock.advanceTo(vblank(1));
  ASSERT_TRUE(hal::isReadable(rig.display.eventFd()));
  const std::optional<hal::FlipEvent> flip = rig.display.takeFlip();
  ASSERT_TRUE(flip.has_value());
  EXPECT_EQ(flip->sequence, 7u);
  EXPECT_EQ(flip->timestamp_ns, vblank(1));
  EXPECT_FALSE(flip->error.has_value());
  EXPECT_FALSE(rig.display.takeFlip().has_value());
  EXPECT_FALSE(hal::isReadable(rig.display.eventFd()));
  EXPECT_TRUE(same(rig.display.lastFrame(), panel(10)));
  EXPECT_EQ(rig.display.lastSequence(), 7u);
  EXPECT_EQ(rig.display.stats().flips, 1u);
}

TEST(SimHalDisplay, ACommitExactlyAtVblankMakesTheNextOne) {
  Rig rig;
  rig.clock.advanceTo(vblank(3));
  ASSERT_TRUE(rig.display.present(panel(1), 1).ok());
  rig.clock.advanceTo(vblank(4) - 1);
  EXPECT_FALSE(rig.display.takeFlip().has_value());
  rig.clock.advanceTo(vblank(4));
  ASSERT_EQ(rig.display.takeFlip()->timestamp_ns, vblank(4));
}

// One flip in flight and the newest queued frame: HalDisplayConformance
// (hal_display_conformance_test.cpp), for every backend.

TEST(SimHalDisplay, ALateConsumerStillGetsTheVblankTimestamp) {
  Rig rig;
  ASSERT_TRUE(rig.display.present(panel(1), 1).ok());
  rig.clock.advanceTo(vblank(10));
  const std::optional<hal::FlipEvent> flip = rig.display.takeFlip();
  ASSERT_TRUE(flip.has_value());
  EXPECT_EQ(flip->timestamp_ns, vblank(1));
}

TEST(SimHalDisplay, CommitFailureShowsInPresentOrInTheNextFlipEvent) {
  Rig rig;
  rig.display.failCommits(1);
  const Status failed = rig.display.present(panel(1), 1);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.error().message.find("injected"), std::string::npos);
  EXPECT_FALSE(rig.display.flipPending());
  EXPECT_EQ(rig.display.stats().commit_failures, 1u);

  ASSERT_TRUE(rig.display.present(panel(2), 2).ok());  // the next one works
  ASSERT_TRUE(rig.display.present(panel(3), 3).ok());  // queued
  rig.display.failCommits(1);                          // its deferred commit will fail
  rig.clock.advanceTo(vblank(1));
  std::optional<hal::FlipEvent> flip = rig.display.takeFlip();
  ASSERT_TRUE(flip.has_value());
  EXPECT_EQ(flip->sequence, 2u);
  EXPECT_FALSE(flip->error.has_value());
  flip = rig.display.takeFlip();
  ASSERT_TRUE(flip.has_value());
  EXPECT_EQ(flip->sequence, 3u);
  ASSERT_TRUE(flip->error.has_value());
  EXPECT_NE(flip->error->message.find("frame 3"), std::string::npos);
  EXPECT_FALSE(rig.display.takeFlip().has_value());
  EXPECT_EQ(rig.display.stats().commit_failures, 2u);
  rig.clock.advanceTo(vblank(5));
  EXPECT_FALSE(rig.display.takeFlip().has_value());
  EXPECT_TRUE(same(rig.display.lastFrame(), panel(2)));  // 3 never shown
}

TEST(SimHalDisplay, ConfiguredCommitFailureFiresAtItsTime) {
  SimDisplayOptions options = smallOptions();
  options.commit_failures.push_back({50'000'000, 1});
  Rig rig(options);
  ASSERT_TRUE(rig.display.present(panel(1), 1).ok());
  rig.clock.advanceTo(50'000'000);
  ASSERT_TRUE(rig.display.takeFlip().has_value());
  EXPECT_FALSE(rig.display.present(panel(2), 2).ok());
  EXPECT_TRUE(rig.display.present(panel(3), 3).ok());
}

TEST(SimHalDisplay, WrongFrameIsAProgrammingError) {
  Rig rig;
  EXPECT_THROW(static_cast<void>(rig.display.present(cv::Mat(kH, kW + 1, CV_8UC3), 1)),
               std::invalid_argument);
  EXPECT_THROW(static_cast<void>(rig.display.present(cv::Mat(kH, kW, CV_8UC4), 1)),
               std::invalid_argument);
}

TEST(SimHalDisplay, WritesEveryNthShownFrameAsPng) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("lenslet_sim_display_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  SimDisplayOptions options = smallOptions();
  options.dump_dir = dir;
  options.dump_every = 2;
  {
    Rig rig(options);
    for (int i = 1; i <= 5; ++i) {
      ASSERT_TRUE(rig.display.present(panel(i * 10), 100 + i).ok());
      rig.clock.advanceTo(vblank(i));
      ASSERT_TRUE(rig.display.takeFlip().has_value());
    }
    EXPECT_EQ(rig.display.dumpedFrames(), 2u);
    EXPECT_EQ(rig.display.dumpFailures(), 0u);
  }
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    files.push_back(entry.path().filename().string());
  }
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"frame_00000102.png", "frame_00000104.png"}));
  const cv::Mat read = cv::imread((dir / "frame_00000104.png").string(), cv::IMREAD_COLOR);
  EXPECT_TRUE(same(read, panel(40)));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lenslet::sim

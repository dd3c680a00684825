// What every Display backend must do (hal/include/hal/display.h), run over
// each one: the simulated panel, and KMS (atomic and legacy) over the fake
// DRM device. What only one backend has (commit flags, vblank timing, dump
// files) stays in that backend's own tests.

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "hal/clock.h"
#include "hal/display.h"
#include "hal/kms/kms_display.h"
#include "hal/unique_fd.h"
#include "sim/hal/sim_display.h"
#include "tests/support/fake_drm_device.h"
#include "tests/support/log_capture.h"

namespace lenslet::hal {
namespace {

constexpr int kW = 50;
constexpr int kH = 20;

// A display of one backend, its mode set to kW x kH, with the means to end
// the flip in flight and to see what the panel shows.
class DisplayRig {
 public:
  virtual ~DisplayRig() = default;
  virtual Display& display() = 0;
  // Completes the flip in flight (the next vblank); returns the time it
  // should carry.
  virtual int64_t completeFlip() = 0;
  // The frame on the panel, as BGR; empty before the first flip.
  virtual cv::Mat shown() = 0;
};

class SimRig final : public DisplayRig {
 public:
  SimRig() : display_(clock_, options()) {
    EXPECT_TRUE(display_.setMode(display_.modes().front()).ok());  // at t = 0
    clock_.advanceTo(1'000'000);
  }
  Display& display() override { return display_; }
  int64_t completeFlip() override {
    // Vblank k is at k / 60 s; the first one after now.
    int64_t k = clock_.nowNs() * 60 / 1'000'000'000 + 1;
    while (vblank(k) <= clock_.nowNs()) {
      ++k;
    }
    clock_.advanceTo(vblank(k));
    return vblank(k);
  }
  cv::Mat shown() override { return display_.lastFrame(); }

 private:
  static int64_t vblank(int64_t k) { return std::llround(static_cast<double>(k) * 1e9 / 60.0); }
  static sim::SimDisplayOptions options() {
    sim::SimDisplayOptions o;
    o.width = kW;
    o.height = kH;
    return o;
  }
  SimulatedClock clock_;
  sim::SimDisplay display_;
};

class KmsRig final : public DisplayRig {
 public:
  explicit KmsRig(bool atomic) {
    testing::FakeCardSpec spec;
    spec.connectors = {{"HDMI-A-1",
                        kms::ConnectorStatus::Connected,
                        {testing::fakeMode(32, 16, 60), testing::fakeMode(kW, kH, 60, true)}}};
    spec.atomic = atomic;
    cards_.add(kCard, spec);
    Result<std::unique_ptr<kms::KmsDisplay>> opened = kms::KmsDisplay::open({}, cards_.cards());
    EXPECT_TRUE(opened.ok()) << opened.error().message;
    if (opened) {
      display_ = std::move(*opened);
    }
  }
  Display& display() override { return *display_; }
  int64_t completeFlip() override {
    const int64_t at = (++completed_) * 1'000'000;
    EXPECT_TRUE(cards_.device(kCard)->completeFlip(at));
    return at;
  }
  cv::Mat shown() override {
    // The buffer of the last flip that completed, XRGB8888 (bytes B, G, R, X).
    const std::vector<testing::FlipCall>& flips = cards_.record(kCard)->flips;
    if (completed_ == 0 || flips.size() < completed_) {
      return {};
    }
    const testing::FlipCall& f = flips[completed_ - 1];
    cv::Mat bgr(static_cast<int>(f.height), static_cast<int>(f.width), CV_8UC3);
    for (int r = 0; r < bgr.rows; ++r) {
      for (int c = 0; c < bgr.cols; ++c) {
        const size_t at = r * size_t{f.pitch} + c * size_t{4};
        bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(f.bytes[at], f.bytes[at + 1], f.bytes[at + 2]);
      }
    }
    return bgr;
  }

 private:
  const std::string kCard = "/dev/dri/card0";
  testing::LogCapture quiet_;  // KMS logs its connectors and mode
  testing::FakeDrmCards cards_;
  std::unique_ptr<kms::KmsDisplay> display_;
  size_t completed_ = 0;
};

struct DisplayBackend {
  std::string name;
  std::function<std::unique_ptr<DisplayRig>()> make;
};

std::string backendName(const ::testing::TestParamInfo<DisplayBackend>& info) {
  return info.param.name;
}

class HalDisplayConformance : public ::testing::TestWithParam<DisplayBackend> {
 protected:
  void SetUp() override {
    rig_ = GetParam().make();
    ASSERT_TRUE(rig_->display().currentMode().has_value());
    ASSERT_EQ(rig_->display().currentMode()->width, kW);
    ASSERT_EQ(rig_->display().currentMode()->height, kH);
  }
  Display& display() { return rig_->display(); }
  std::unique_ptr<DisplayRig> rig_;
};

cv::Mat panel(int value) {
  return cv::Mat(kH, kW, CV_8UC3, cv::Scalar(value, value / 2, 255 - value));
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

TEST_P(HalDisplayConformance, NothingPresentedNothingToTake) {
  EXPECT_FALSE(isReadable(display().eventFd()));
  EXPECT_FALSE(display().takeFlip().has_value());
  EXPECT_FALSE(display().flipPending());
  EXPECT_FALSE(display().frameQueued());
  EXPECT_TRUE(rig_->shown().empty());
}

TEST_P(HalDisplayConformance, OneFlipInFlightAndTheNewestQueuedFrameWins) {
  // The caller reuses one buffer: the display must have copied it.
  cv::Mat buffer = panel(10);
  ASSERT_TRUE(display().present(buffer, 1).ok());
  EXPECT_TRUE(display().flipPending());
  EXPECT_FALSE(display().frameQueued());
  for (uint64_t seq = 2; seq <= 4; ++seq) {
    panel(static_cast<int>(10 * seq)).copyTo(buffer);
    ASSERT_TRUE(display().present(buffer, seq).ok());  // 2 queued, then replaced by 3, 4
  }
  panel(99).copyTo(buffer);
  EXPECT_TRUE(display().frameQueued());
  EXPECT_EQ(display().stats().replaced, 2u);
  EXPECT_FALSE(isReadable(display().eventFd()));
  EXPECT_FALSE(display().takeFlip().has_value());

  const int64_t first_at = rig_->completeFlip();
  EXPECT_TRUE(isReadable(display().eventFd()));
  const std::optional<FlipEvent> first = display().takeFlip();
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->sequence, 1u);
  EXPECT_EQ(first->timestamp_ns, first_at);
  EXPECT_FALSE(first->error.has_value());
  EXPECT_TRUE(same(rig_->shown(), panel(10)));
  // The queued frame went out when 1 completed: only the newest, frame 4.
  EXPECT_TRUE(display().flipPending());
  EXPECT_FALSE(display().frameQueued());
  EXPECT_FALSE(display().takeFlip().has_value());
  EXPECT_FALSE(isReadable(display().eventFd()));

  const int64_t second_at = rig_->completeFlip();
  const std::optional<FlipEvent> second = display().takeFlip();
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->sequence, 4u);
  EXPECT_EQ(second->timestamp_ns, second_at);
  EXPECT_TRUE(same(rig_->shown(), panel(40)));
  EXPECT_EQ(display().stats().flips, 2u);
  EXPECT_EQ(display().stats().presented, 4u);
  EXPECT_FALSE(display().flipPending());
  EXPECT_FALSE(display().takeFlip().has_value());
}

TEST_P(HalDisplayConformance, AFrameOfAnotherSizeOrTypeIsAProgrammingError) {
  EXPECT_THROW(static_cast<void>(display().present(cv::Mat(kH + 1, kW, CV_8UC3), 1)),
               std::invalid_argument);
  EXPECT_THROW(static_cast<void>(display().present(cv::Mat(kH, kW, CV_8UC4), 1)),
               std::invalid_argument);
  EXPECT_FALSE(display().flipPending());
  EXPECT_EQ(display().stats().presented, 0u);
}

TEST_P(HalDisplayConformance, OffersItsModeAndRefusesOneItDoesNotOffer) {
  const std::vector<DisplayMode> modes = display().modes();
  ASSERT_FALSE(modes.empty());
  bool offered = false;
  for (const DisplayMode& m : modes) {
    offered = offered || (m.width == kW && m.height == kH);
  }
  EXPECT_TRUE(offered);
  const Status bad = display().setMode({1234, 567, 60.0, "", false});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("1234x567"), std::string::npos) << bad.error().message;
  ASSERT_TRUE(display().currentMode().has_value());
  EXPECT_EQ(display().currentMode()->width, kW);
}

TEST_P(HalDisplayConformance, SettingTheModeForgetsTheFlipInFlightAndTheQueuedFrame) {
  ASSERT_TRUE(display().present(panel(1), 1).ok());
  ASSERT_TRUE(display().present(panel(2), 2).ok());
  const DisplayMode mode = *display().currentMode();
  ASSERT_TRUE(display().setMode(mode).ok());
  EXPECT_FALSE(display().flipPending());
  EXPECT_FALSE(display().frameQueued());
  EXPECT_FALSE(display().takeFlip().has_value());
}

INSTANTIATE_TEST_SUITE_P(
    EveryBackend, HalDisplayConformance,
    ::testing::Values(
        DisplayBackend{"Sim", [] { return std::unique_ptr<DisplayRig>(new SimRig); }},
        DisplayBackend{"KmsAtomic",
                       [] { return std::unique_ptr<DisplayRig>(new KmsRig(/*atomic=*/true)); }},
        DisplayBackend{"KmsLegacy",
                       [] { return std::unique_ptr<DisplayRig>(new KmsRig(/*atomic=*/false)); }}),
    backendName);

}  // namespace
}  // namespace lenslet::hal

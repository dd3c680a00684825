// Panel presentation on the simulated display and a lockstep clock: the
// configured mode is chosen (or its absence named), each new EIA is counted
// when its flip shows it while status refreshes are not, the panel shown
// holds the EIA in its rectangle beside the status area, every K-th frame
// is dumped, and a failed commit is a fault until a flip succeeds.

#include "firmware/panel_presenter.h"

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <unistd.h>

#include "config/unit_config.h"
#include "firmware/status_panel.h"
#include "hal/clock.h"
#include "sim/hal/sim_display.h"
#include "tests/support/log_capture.h"

namespace lenslet::firmware {
namespace {

// 10 x 10 lenses of 28 px: a 280 x 280 EIA centred on a 1600 x 900 panel.
UnitConfig smallUnit() {
  UnitConfig config;
  config.display.lenses_x = 10;
  config.display.lenses_y = 10;
  config.display.panel_width_px = 1600;
  config.display.panel_height_px = 900;
  return config;
}

sim::SimDisplayOptions panelOf(int width, int height) {
  sim::SimDisplayOptions options;
  options.width = width;
  options.height = height;
  return options;
}

struct Shown {
  PresentedFrame info;
  cv::Mat panel;
};

struct Rig {
  explicit Rig(std::filesystem::path dump_dir = {}, int dump_every = 0,
               sim::SimDisplayOptions display_options = panelOf(1600, 900))
      : display(clock, display_options),
        presenter(display, clock, smallUnit(), std::move(dump_dir), dump_every) {}

  // Lets the next vblank pass and takes its flip.
  void nextFlip() {
    clock.advanceTo(display.nextVblankAfter(clock.nowNs()));
    presenter.onFlips([this](const PresentedFrame& f) {
      shown.push_back({f, f.panel->clone()});
      return true;
    });
  }

  hal::SimulatedClock clock;
  sim::SimDisplay display;
  PanelPresenter presenter;
  std::vector<Shown> shown;
};

cv::Mat eiaOf(const cv::Scalar& bgr) {
  return cv::Mat(280, 280, CV_8UC3, bgr);
}

const StatusLines kStatus{{"Lenslet", false}, {"Camera: streaming", false}};

TEST(FirmwarePanelPresenter, SetsTheConfiguredModeAndLaysOutThePanel) {
  Rig rig;
  ASSERT_TRUE(rig.presenter.setUp());
  EXPECT_TRUE(rig.presenter.up());
  ASSERT_TRUE(rig.display.currentMode().has_value());
  EXPECT_EQ(rig.display.currentMode()->width, 1600);
  EXPECT_EQ(rig.display.currentMode()->height, 900);
  EXPECT_EQ(rig.presenter.eiaRect(), cv::Rect(660, 310, 280, 280));
  EXPECT_TRUE(rig.presenter.showsStatus());
}

TEST(FirmwarePanelPresenter, APanelWithoutTheModeIsAConfigurationError) {
  Rig rig({}, 0, panelOf(1024, 768));
  const Status s = rig.presenter.setUp();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().kind, ErrorKind::Configuration);
  EXPECT_NE(s.error().message.find("no mode of 1600x900"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("1024x768@60 (preferred)"), std::string::npos);
  EXPECT_FALSE(rig.presenter.up());
  // Nothing is presented on a display that is not up.
  const PresentOutcome outcome = rig.presenter.present(false, kStatus, true);
  EXPECT_FALSE(outcome.commit_failed);
  EXPECT_EQ(rig.display.stats().presented, 0u);
}

TEST(FirmwarePanelPresenter, NewEiasAreCountedWhenShownAndRefreshesAreNot) {
  Rig rig;
  ASSERT_TRUE(rig.presenter.setUp());
  rig.presenter.present(false, kStatus, true);  // the status panel before any frame
  rig.nextFlip();
  rig.presenter.setEia(eiaOf({0, 0, 255}), "near", 32.0, ModelMethod::Polygon);
  rig.presenter.present(true, kStatus, true);
  rig.nextFlip();
  rig.presenter.present(false, kStatus, true);
  rig.nextFlip();
  rig.presenter.setEia(eiaOf({0, 255, 0}), "far", 53.0, ModelMethod::Points);
  rig.presenter.present(true, kStatus, true);
  rig.nextFlip();

  ASSERT_EQ(rig.shown.size(), 4u);
  EXPECT_EQ(rig.presenter.presented(), 2u);
  const bool new_eia[] = {false, true, false, true};
  const uint64_t number[] = {0, 1, 1, 2};
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(rig.shown[i].info.new_eia, new_eia[i]);
    EXPECT_EQ(rig.shown[i].info.number, number[i]);
    EXPECT_EQ(rig.shown[i].info.eia_rect, cv::Rect(660, 310, 280, 280));
  }
  EXPECT_EQ(rig.shown[1].info.preset_name, "near");
  EXPECT_EQ(rig.shown[3].info.preset_name, "far");
  EXPECT_EQ(rig.shown[3].info.depth_mm, 53.0);
  EXPECT_EQ(rig.shown[3].info.method, ModelMethod::Points);
  EXPECT_EQ(rig.presenter.lastFlipNs(), rig.shown[3].info.timestamp_ns);
  EXPECT_EQ(rig.display.lastSequence(), 4u);

  // What was shown: the EIA in its rectangle, the status area drawn beside
  // it on the dark background.
  const cv::Mat& last = rig.shown[3].panel;
  EXPECT_EQ(cv::norm(last(rig.shown[3].info.eia_rect), eiaOf({0, 255, 0}), cv::NORM_INF), 0.0);
  EXPECT_EQ(
      cv::norm(rig.shown[1].panel(rig.shown[1].info.eia_rect), eiaOf({0, 0, 255}), cv::NORM_INF),
      0.0);
  const auto area = statusArea(last.size(), rig.shown[3].info.eia_rect);
  ASSERT_TRUE(area.has_value());
  EXPECT_GT(cv::norm(last(*area), cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::norm(last(cv::Rect(0, 0, 8, 8)), cv::NORM_INF), 0.0);  // black background
  EXPECT_EQ(cv::norm(last, rig.display.lastFrame(), cv::NORM_INF), 0.0);
}

TEST(FirmwarePanelPresenter, EveryKthNewFrameIsDumped) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("lenslet_panel_presenter_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  {
    Rig rig(dir, 2);
    ASSERT_TRUE(rig.presenter.setUp());
    for (int i = 1; i <= 5; ++i) {
      rig.presenter.setEia(eiaOf({40.0 * i, 0, 0}), "middle", 43.0, ModelMethod::Polygon);
      rig.presenter.present(true, kStatus, false);
      rig.nextFlip();
      rig.presenter.present(false, kStatus, false);  // refreshes are never dumped
      rig.nextFlip();
    }
    EXPECT_EQ(rig.presenter.presented(), 5u);
  }
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    files.push_back(entry.path().filename().string());
  }
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"eia-000002.png", "eia-000004.png", "panel-000002.png",
                                             "panel-000004.png"}));
  std::filesystem::remove_all(dir);
}

TEST(FirmwarePanelPresenter, AFailedCommitIsAFaultUntilAFlipSucceeds) {
  Rig rig;
  ASSERT_TRUE(rig.presenter.setUp());
  rig.display.failCommits(1);
  const PresentOutcome failed = rig.presenter.present(false, kStatus, true);
  EXPECT_TRUE(failed.commit_failed);
  EXPECT_EQ(rig.presenter.fault().rfind("display: ", 0), 0u) << rig.presenter.fault();
  rig.presenter.present(false, kStatus, true);
  rig.nextFlip();
  EXPECT_EQ(rig.presenter.fault(), "");
  ASSERT_EQ(rig.shown.size(), 1u);
  EXPECT_EQ(rig.display.stats().commit_failures, 1u);
}

TEST(FirmwarePanelPresenter, AnEiaOfTheWrongSizeIsNotDrawn) {
  Rig rig;
  ASSERT_TRUE(rig.presenter.setUp());
  rig.presenter.setEia(cv::Mat(100, 100, CV_8UC3, cv::Scalar(255, 255, 255)), "middle", 43.0,
                       ModelMethod::Polygon);
  EXPECT_TRUE(rig.presenter.present(true, kStatus, true).eia_wrong_size);
  rig.nextFlip();
  ASSERT_EQ(rig.shown.size(), 1u);
  EXPECT_EQ(cv::norm(rig.shown[0].panel(rig.shown[0].info.eia_rect), cv::NORM_INF), 0.0);
}

TEST(FirmwarePanelPresenter, AMovedEiaRectangleDropsTheHeldEia) {
  Rig rig;
  ASSERT_TRUE(rig.presenter.setUp());
  rig.presenter.setEia(eiaOf({255, 255, 255}), "middle", 43.0, ModelMethod::Polygon);
  rig.presenter.present(true, kStatus, true);
  rig.nextFlip();
  UnitConfig moved = smallUnit();
  moved.display.eia_offset_x_px = 100;
  moved.display.eia_offset_y_px = 50;
  rig.presenter.reconfigure(moved);
  EXPECT_EQ(rig.presenter.eiaRect(), cv::Rect(100, 50, 280, 280));
  rig.presenter.present(false, kStatus, true);
  rig.nextFlip();
  ASSERT_EQ(rig.shown.size(), 2u);
  // The panel was cleared (the status area may now lie where the EIA was),
  // and the dropped EIA's white is nowhere, at the old place or the new.
  cv::Mat white;
  cv::inRange(rig.shown[1].panel, cv::Scalar(255, 255, 255), cv::Scalar(255, 255, 255), white);
  EXPECT_EQ(cv::countNonZero(white), 0);
  EXPECT_EQ(cv::norm(rig.shown[1].panel(cv::Rect(100, 50, 280, 280)), cv::NORM_INF), 0.0);
  EXPECT_EQ(rig.shown[1].info.eia_rect, cv::Rect(100, 50, 280, 280));
}

// A panel whose cable the test pulls: commits fail while it is away, and a
// flip completes as soon as it is committed.
class UnpluggablePanel final : public hal::Display {
 public:
  hal::DisplayLink link = hal::DisplayLink::Connected;

  std::vector<hal::DisplayMode> modes() const override {
    return {{1600, 900, 60.0, hal::modeName(1600, 900, 60.0), true}};
  }
  int eventFd() const override { return -1; }
  hal::DisplayLink checkLink() override { return link; }

 protected:
  Status setModeDevice(const hal::DisplayMode&) override { return Ok{}; }
  Status commitDevice(const cv::Mat&, uint64_t) override {
    if (link == hal::DisplayLink::Disconnected) {
      return Error::device("commit: no such device");
    }
    committed_ = true;
    return Ok{};
  }
  std::optional<int64_t> takeCompletedFlipDevice() override {
    if (!committed_) {
      return std::nullopt;
    }
    committed_ = false;
    return ++flips_ * 16'666'667;
  }

 private:
  bool committed_ = false;
  int64_t flips_ = 0;
};

TEST(FirmwarePanelPresenter, AnUnpluggedPanelIsReportedOncePerUnplugging) {
  testing::LogCapture log;
  hal::SimulatedClock clock;
  UnpluggablePanel panel;
  PanelPresenter presenter(panel, clock, smallUnit(), {}, 0);
  ASSERT_TRUE(presenter.setUp());
  const auto unplugWarnings = [&log] {
    const std::vector<std::string> all = log.messages("lensletd");
    return std::count(all.begin(), all.end(), "display: unplugged; waiting for it to return");
  };

  panel.link = hal::DisplayLink::Disconnected;
  for (int second = 0; second < 5; ++second) {
    // The service's loop: a link check, then a refresh that the panel refuses.
    presenter.checkLink();
    EXPECT_TRUE(presenter.present(false, kStatus, false).commit_failed);
  }
  EXPECT_EQ(unplugWarnings(), 1);
  EXPECT_EQ(presenter.fault().rfind("display: ", 0), 0u) << presenter.fault();

  panel.link = hal::DisplayLink::Restored;
  presenter.checkLink();
  EXPECT_EQ(presenter.fault(), "");
  panel.link = hal::DisplayLink::Connected;
  EXPECT_FALSE(presenter.present(false, kStatus, false).commit_failed);

  // Pulled again: said again, once.
  panel.link = hal::DisplayLink::Disconnected;
  presenter.checkLink();
  presenter.present(false, kStatus, false);
  presenter.checkLink();
  EXPECT_EQ(unplugWarnings(), 2);
}

}  // namespace
}  // namespace lenslet::firmware

// lensletd's service on the simulated HAL, in simulated time: presets chosen
// by scripted buttons put the sharpest reconstruction at the preset's depth,
// the status panel shows the active preset, contact bounce counts once, and
// a stalled camera stops the watchdog and shows on the panel.

#include "firmware/service.h"

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "config/unit_config.h"
#include "firmware/devices.h"
#include "firmware/notifier.h"
#include "firmware/status_panel.h"
#include "firmware/text_renderer.h"
#include "hal/clock.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/optics/display_geometry.h"
#include "sim/hal/sim_backends.h"

namespace lenslet::firmware {
namespace {

class RecordingNotifier final : public Notifier {
 public:
  RecordingNotifier(const hal::Clock& clock, std::optional<int64_t> watchdog_ns)
      : clock_(clock), watchdog_ns_(watchdog_ns) {}
  void notify(std::string_view state) override {
    messages.push_back({clock_.nowNs(), std::string(state)});
  }
  std::optional<int64_t> watchdogIntervalNs() const override { return watchdog_ns_; }

  std::vector<int64_t> times(std::string_view state) const {
    std::vector<int64_t> out;
    for (const auto& m : messages) {
      if (m.second.find(state) != std::string::npos) {
        out.push_back(m.first);
      }
    }
    return out;
  }

  std::vector<std::pair<int64_t, std::string>> messages;

 private:
  const hal::Clock& clock_;
  std::optional<int64_t> watchdog_ns_;
};

struct Shown {
  PresentedFrame info;
  cv::Mat panel;
};

struct ServiceRun {
  int exit_code = -1;
  std::vector<Shown> frames;  // new EIAs and status refreshes, in order
  std::vector<hal::ButtonEvent> buttons;
  std::unique_ptr<hal::SimulatedClock> clock;
  std::unique_ptr<RecordingNotifier> notifier;
  int final_preset = -1;
};

// The service as lensletd --sim runs it, from a configuration text.
ServiceRun runService(const std::string& toml, uint64_t frames,
                      std::optional<int64_t> watchdog_ns = std::nullopt) {
  sim::registerSimBackends();
  ServiceRun run;
  auto config = parseUnitConfig(toml, "service-test.toml");
  EXPECT_TRUE(config) << (config ? "" : config.error().message);
  if (!config) {
    return run;
  }
  run.clock = std::make_unique<hal::SimulatedClock>();
  run.notifier = std::make_unique<RecordingNotifier>(*run.clock, watchdog_ns);
  auto devices = createDevices(*config, *run.clock);
  EXPECT_TRUE(devices) << (devices ? "" : devices.error().message);
  if (!devices) {
    return run;
  }
  ServiceOptions options;
  options.max_frames = frames;
  Service service(std::move(*config), *run.clock, std::move(devices->camera),
                  std::move(devices->display), std::move(devices->buttons), *run.notifier, nullptr,
                  std::move(options));
  service.on_presented = [&](const PresentedFrame& f) {
    run.frames.push_back({f, f.panel->clone()});
  };
  service.on_button = [&](const hal::ButtonEvent& e) { run.buttons.push_back(e); };
  run.exit_code = service.run();
  run.final_preset = service.controls().presetIndex();
  return run;
}

// A panel just big enough for the EIA and the status panel keeps the tests
// quick; the geometry of the lens array is the default one.
constexpr const char* kSmallPanel = R"(
[panel]
width_px = 1600
height_px = 900
)";

// The simulated panel (of that size) and buttons playing `script`.
std::string simPanelAndButtons(const std::string& script) {
  return R"(
[display]
backend = "sim"
[display.sim]
width = 1600
height = 900
[buttons]
backend = "sim"
[buttons.sim]
buttons = ["preset1", "preset2", "preset3", "next", "mode"]
script = """
)" + script +
         R"("""
)";
}

std::string posterConfig(const std::string& script) {
  return std::string(kSmallPanel) + R"(
[mapping]
far_mm = 2000.0
[camera]
backend = "sim"
[camera.sim]
generator = "kinect2"
fps = 5.0
[camera.sim.kinect2]
scene = ")" +
         std::string(LENSLET_SOURCE_DIR) +
         R"(/sim/scenes/poster.toml"
)" + simPanelAndButtons(script);
}

// The plane tests need no particular optics: a 10 x 10 lens array renders
// ten times faster.
std::string planeConfig(const std::string& camera_extra, const std::string& script) {
  return std::string(kSmallPanel) + R"(
[lens_array]
count_x = 10
count_y = 10
[camera]
backend = "sim"
[camera.sim]
generator = "plane"
fps = 10.0
)" + camera_extra +
         R"(
)" + simPanelAndButtons(script);
}

// Focus measure of a reconstruction: gradient energy of its luma over the
// central part, at half resolution so that the one-pixel seams between
// lens cells of a defocused reconstruction do not count as detail.
double sharpness(const cv::Mat& ciir) {
  cv::Mat gray, gx, gy;
  cv::cvtColor(ciir, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(gray, CV_32F);
  const cv::Rect centre(ciir.cols / 5, ciir.rows / 5, ciir.cols * 3 / 5, ciir.rows * 3 / 5);
  cv::resize(gray(centre), gray, {}, 0.5, 0.5, cv::INTER_AREA);
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  return cv::mean(gx.mul(gx) + gy.mul(gy))[0];
}

// The depth (mm, 1 mm steps) where the EIA reconstructs sharpest.
double sharpestDepth(const cv::Mat& eia) {
  const DisplayGeometry display{UnitConfig{}.display};
  double best_z = 0, best = -1;
  for (double z = 24.0; z <= 62.0; z += 1.0) {
    const double s = sharpness(reconstructCiir(eia, display, z));
    if (s > best) {
      best = s;
      best_z = z;
    }
  }
  return best_z;
}

const Shown* lastNewFrameAt(const ServiceRun& run, double depth_mm) {
  const Shown* found = nullptr;
  for (const Shown& f : run.frames) {
    if (f.info.new_eia && f.info.depth_mm == depth_mm) {
      found = &f;
    }
  }
  return found;
}

bool statusHas(const StatusLines& lines, const std::string& text) {
  return std::any_of(lines.begin(), lines.end(),
                     [&](const StatusLine& l) { return l.text.find(text) != std::string::npos; });
}

TEST(FirmwareService, PresetButtonsMoveTheSharpestPlane) {
  // Starts at "middle" (43 mm); preset1 = near (32 mm) at 0.1 s, preset3 =
  // far (53 mm) at 0.65 s; camera frames every 200 ms.
  const ServiceRun run = runService(posterConfig("100 press preset1\n150 release preset1\n"
                                                 "650 press preset3\n700 release preset3\n"),
                                    6);
  ASSERT_EQ(run.exit_code, kExitOk);
  const Shown* near = lastNewFrameAt(run, 32.0);
  const Shown* far = lastNewFrameAt(run, 53.0);
  ASSERT_NE(near, nullptr);
  ASSERT_NE(far, nullptr);
  EXPECT_EQ(far->info.number, 6u);  // the last frame is at the last preset

  const cv::Mat near_eia = near->panel(near->info.eia_rect);
  const cv::Mat far_eia = far->panel(far->info.eia_rect);
  EXPECT_NEAR(sharpestDepth(near_eia), 32.0, 2.0);
  EXPECT_NEAR(sharpestDepth(far_eia), 53.0, 2.0);

  // The status panel names the preset each frame was rendered at.
  EXPECT_TRUE(statusHas(near->info.status, "near - 32 mm"));
  EXPECT_TRUE(statusHas(far->info.status, "far - 53 mm"));
  EXPECT_FALSE(statusHas(far->info.status, "near"));
}

TEST(FirmwareService, StatusPanelDrawsTheActivePreset) {
  const ServiceRun run = runService(planeConfig("", "300 press preset1\n400 release preset1\n"), 8);
  ASSERT_EQ(run.exit_code, kExitOk);
  const Shown& last = run.frames.back();
  ASSERT_TRUE(statusHas(last.info.status, "near - 32 mm"));
  // What the panel shows in the status area is those lines, drawn: the same
  // drawing made here matches it, and the lines of another preset do not.
  const auto area = statusArea(last.panel.size(), last.info.eia_rect);
  ASSERT_TRUE(area.has_value());
  TextRenderer text;
  ASSERT_FALSE(text.usingFallback()) << text.problem();
  cv::Mat expected = last.panel.clone();
  StatusPanel(text).draw(expected, *area, last.info.status);
  StatusLines other = last.info.status;
  other[1].text = "Preset 2/3: middle - 43 mm";
  cv::Mat wrong = last.panel.clone();
  StatusPanel(text).draw(wrong, *area, other);
  EXPECT_EQ(cv::norm(last.panel(*area), expected(*area), cv::NORM_L1), 0.0);
  EXPECT_GT(cv::norm(last.panel(*area), wrong(*area), cv::NORM_L1), 1000.0);
  // Glyphs are really there: bright text pixels on the dark panel.
  cv::Mat gray;
  cv::cvtColor(last.panel(*area), gray, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(gray > 200), 500);
}

TEST(FirmwareService, BouncingContactsCountAsOnePress) {
  // "next" once (with the simulator's contact bounce), a short press: one
  // step from middle to far, not two (which would wrap to near).
  const ServiceRun run = runService(planeConfig("", "300 press next\n450 release next\n"), 25);
  ASSERT_EQ(run.exit_code, kExitOk);
  const auto presses = std::count_if(run.buttons.begin(), run.buttons.end(), [](const auto& e) {
    return e.button == "next" && e.action == hal::ButtonAction::Press;
  });
  EXPECT_EQ(presses, 1);
  EXPECT_EQ(run.final_preset, 2);
  EXPECT_EQ(run.frames.back().info.preset_name, "far");
  // Once a second the panel and STATUS= report the frame rate: the 10 Hz
  // camera's frames between 1 s and 2 s, shown from 2 s on (the press at
  // 0.3 s re-rendered the held frame once, in the first second).
  bool rate_shown = false;
  for (const Shown& f : run.frames) {
    if (f.info.timestamp_ns > 2000 * hal::kNsPerMs &&
        statusHas(f.info.status, "Frame rate: 10.0 fps")) {
      rate_shown = true;
    }
  }
  EXPECT_TRUE(rate_shown);
  EXPECT_FALSE(run.notifier->times("10.0 fps, camera streaming").empty());
}

TEST(FirmwareService, LongPressFiresOnlyTheLongAction) {
  // "next" held 1.5 s: its long action (previous: middle -> near), and not
  // its short one.
  const ServiceRun run = runService(planeConfig("", "300 press next\n1800 release next\n"), 25);
  ASSERT_EQ(run.exit_code, kExitOk);
  EXPECT_EQ(run.final_preset, 0);
}

TEST(FirmwareService, StalledCameraStopsTheWatchdogAndShowsOnThePanel) {
  // Frames at 10 Hz; the camera stalls from 1.0 s to 2.5 s (detected after
  // its 300 ms stall timeout); watchdog every 400 ms, pinged every 200 ms.
  const ServiceRun run = runService(
      planeConfig("faults = [ { kind = \"stall\", at_ms = 1000, duration_ms = 1500 } ]", ""), 35,
      400 * hal::kNsPerMs);
  ASSERT_EQ(run.exit_code, kExitOk);
  const auto ready = run.notifier->times("READY=1");
  ASSERT_EQ(ready.size(), 1u);
  const auto pings = run.notifier->times("WATCHDOG=1");
  ASSERT_FALSE(pings.empty());
  const int64_t ms = hal::kNsPerMs;
  const auto count_in = [&](int64_t from, int64_t to) {
    return std::count_if(pings.begin(), pings.end(),
                         [&](int64_t t) { return t >= from && t < to; });
  };
  EXPECT_GE(count_in(ready[0], 1000 * ms), 3);
  EXPECT_EQ(count_in(1300 * ms + 1, 2500 * ms), 0);  // stalled: no pings
  EXPECT_GE(count_in(2700 * ms, 3500 * ms), 3);      // back: pings again
  EXPECT_GT(pings.front(), ready[0] - 1);            // none before READY

  // The panel says so while it lasts, and stops saying so after.
  bool stalled_shown = false, streaming_after = false;
  for (const Shown& f : run.frames) {
    if (f.info.timestamp_ns > 1400 * ms && f.info.timestamp_ns < 2500 * ms &&
        statusHas(f.info.status, "Camera: stalled")) {
      stalled_shown = true;
      EXPECT_TRUE(f.info.status[4].fault);
    }
    if (f.info.timestamp_ns > 2800 * ms && statusHas(f.info.status, "Camera: streaming")) {
      streaming_after = true;
    }
  }
  EXPECT_TRUE(stalled_shown);
  EXPECT_TRUE(streaming_after);
  EXPECT_EQ(run.notifier->times("STOPPING=1").size(), 1u);
}

TEST(FirmwareService, ReadyWaitsForTheCamera) {
  // A camera that disconnects before its first frame: no READY while it is
  // away (the start is extended instead), READY once it streams.
  const ServiceRun run = runService(
      planeConfig("faults = [ { kind = \"disconnect\", at_ms = 0, duration_ms = 300 } ]", ""), 5);
  ASSERT_EQ(run.exit_code, kExitOk);
  const auto ready = run.notifier->times("READY=1");
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_GE(ready[0], 300 * hal::kNsPerMs);
  const auto extend = run.notifier->times("EXTEND_TIMEOUT_USEC=");
  ASSERT_FALSE(extend.empty());
  EXPECT_LT(extend.front(), ready[0]);
}

TEST(FirmwareService, APanelWithoutTheConfiguredModeIsAConfigurationError) {
  // The simulated display offers 1024x768 (and others), not the panel's
  // 1600x900: exit 78 before any frame, saying so in STATUS=, and stop
  // cleanly (once this crashed on the way out, for want of a renderer).
  const ServiceRun run = runService(std::string(kSmallPanel) + R"(
[lens_array]
count_x = 10
count_y = 10
[camera]
backend = "sim"
[display]
backend = "sim"
[display.sim]
width = 1024
height = 768
[buttons]
backend = "none"
)",
                                    1);
  EXPECT_EQ(run.exit_code, kExitConfigError);
  EXPECT_TRUE(run.frames.empty());
  ASSERT_EQ(run.notifier->times("STATUS=display failed: no mode of 1600x900").size(), 1u);
  EXPECT_EQ(run.notifier->times("STOPPING=1").size(), 1u);
  EXPECT_TRUE(run.notifier->times("READY=1").empty());
}

TEST(FirmwareService, UnknownBackendTableIsAConfigurationError) {
  sim::registerSimBackends();
  auto config = parseUnitConfig("[camera]\nbackend = \"sim\"\n[camera.kinnect2]\nserial = \"x\"\n",
                                "typo.toml");
  ASSERT_TRUE(config) << config.error().message;
  hal::SimulatedClock clock;
  auto devices = createDevices(*config, clock);
  ASSERT_FALSE(devices);
  EXPECT_EQ(devices.error().kind, ErrorKind::Configuration);
  EXPECT_NE(devices.error().message.find("typo.toml: [camera.kinnect2]"), std::string::npos)
      << devices.error().message;
}

}  // namespace
}  // namespace lenslet::firmware

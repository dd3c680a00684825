// The temporal depth filter on the simulated Kinect v2, flying pixels and
// all. A still scene gives a steady picture: consecutive CIIRs at the
// preset plane agree to 35 dB or better, clearly more than without the
// filter. A moving subject is shown at most one frame late.

#include "sim/world/flicker.h"

#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet::sim {
namespace {

class SimWorldFlicker : public ::testing::TestWithParam<std::string> {};

TEST_P(SimWorldFlicker, TheTemporalFilterSteadiesAStillScene) {
  auto scene = builtinScene(GetParam());
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto kinect = defaultKinect2SimSpec();
  ASSERT_TRUE(kinect.ok()) << kinect.error().message;
  kinect->render_color = true;
  ThreadPool pool(2);
  FlickerSetup setup;
  setup.mapping.scale = ScaleMode::Paper;
  setup.mapping.near_mm = 500.0;
  setup.mapping.far_mm = 2000.0;
  setup.frames = 4;
  const Flicker flicker = measureFlicker(*scene, *kinect, setup, TemporalFilterSpec{}, pool);
  RecordProperty("filtered_db", std::to_string(flicker.filtered_db));
  RecordProperty("unfiltered_db", std::to_string(flicker.unfiltered_db));
  std::printf("flicker %s: %.1f dB filtered, %.1f dB unfiltered\n", GetParam().c_str(),
              flicker.filtered_db, flicker.unfiltered_db);
  EXPECT_GE(flicker.filtered_db, 35.0);
  // Unfiltered, the silhouettes' flying pixels (a new mixture every frame)
  // keep every scene near or below 35 dB; the filter holds them still.
  EXPECT_GT(flicker.filtered_db, flicker.unfiltered_db + 5.0);
}

INSTANTIATE_TEST_SUITE_P(PaperScenes, SimWorldFlicker,
                         ::testing::Values("basic", "complicated", "multi"));

// The subject's footprint: depth nearer than `limit_mm`.
cv::Mat nearMask(const cv::Mat& depth_mm, float limit_mm) {
  cv::Mat mask = (depth_mm > 0.0f) & (depth_mm < limit_mm);
  return mask;
}

// A box crossing the view at 15 mm a frame (0.45 m/s at 30 frames/s), 1 m
// away in front of a wall, filmed with noise and flying pixels. What the
// filter shows of it must be where it is or where it was one frame ago:
// nothing left from two frames ago, nothing missing that both frames hold.
// Two pixels of slack on every side are the silhouettes' mixed pixels.
TEST(SimWorldMotion, AMovingSubjectIsShownAtMostOneFrameLate) {
  constexpr std::string_view kScene = R"toml(
name = "crossing"
subject = ["box"]
[background]
distance_mm = 1800
[[object]]
name = "box"
type = "box"
size_mm = [300, 300, 200]
pose = { position_mm = [-150, 0, 1000] }
motion = { velocity_mm_s = [450, 0, 0] }
texture = { type = "checker", squares = 6, colors = ["#804020", "#e0c080"] }
)toml";
  auto scene = parseScene(kScene, "crossing", ".");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto noisy = defaultKinect2SimSpec();
  ASSERT_TRUE(noisy.ok()) << noisy.error().message;
  noisy->render_color = false;
  Kinect2SimSpec clean = *noisy;
  clean.noise = false;
  SimulatedKinect2 camera(*scene, *noisy, 2);
  SimulatedKinect2 truth_camera(*scene, clean, 2);
  TemporalDepthFilter filter(TemporalFilterSpec{});
  const cv::Mat slack = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5));
  cv::Mat truth_before;
  for (int k = 0; k < 12; ++k) {
    const double t = k / 30.0;
    const auto seq = static_cast<uint64_t>(k + 1);
    const cv::Mat shown = nearMask(filter.apply(camera.capture(t, seq).depth_mm), 1400.0f);
    const cv::Mat truth = nearMask(truth_camera.capture(t, seq).depth_mm, 1400.0f);
    if (k >= 2) {
      cv::Mat allowed, required;
      cv::dilate(truth | truth_before, allowed, slack);
      cv::erode(truth & truth_before, required, slack);
      const int stale = cv::countNonZero(shown & ~allowed);
      const int missing = cv::countNonZero(required & ~shown);
      const int area = cv::countNonZero(truth);
      // A frame more of lag leaves a strip of about 3 px (after the slack)
      // down the box's side: 400-600 px, some 3 % of its area.
      EXPECT_LT(stale, area / 400) << "frame " << k << ": " << stale << " of " << area;
      EXPECT_LT(missing, area / 400) << "frame " << k << ": " << missing << " of " << area;
    }
    truth_before = truth;
  }
}

// The same box coming toward the unit at 15 mm a frame: its face is shown
// one frame late when the motion starts (it starts at t = 0 here, so at
// once), then where it is, within a quarter of a frame's stride.
TEST(SimWorldMotion, AnApproachingSubjectIsTrackedInDepth) {
  constexpr std::string_view kScene = R"toml(
name = "approaching"
subject = ["box"]
[background]
distance_mm = 1800
[[object]]
name = "box"
type = "box"
size_mm = [300, 300, 200]
pose = { position_mm = [0, 0, 1200] }
motion = { velocity_mm_s = [0, 0, -450] }
texture = { type = "checker", squares = 6, colors = ["#804020", "#e0c080"] }
)toml";
  auto scene = parseScene(kScene, "approaching", ".");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto noisy = defaultKinect2SimSpec();
  ASSERT_TRUE(noisy.ok()) << noisy.error().message;
  noisy->render_color = false;
  SimulatedKinect2 camera(*scene, *noisy, 2);
  TemporalDepthFilter filter(TemporalFilterSpec{});
  constexpr double kStride = 15.0;
  for (int k = 0; k < 12; ++k) {
    const double t = k / 30.0;
    const double face_mm = 1100.0 - kStride * k + noisy->depth_offset_mm;
    const cv::Mat shown = filter.apply(camera.capture(t, static_cast<uint64_t>(k + 1)).depth_mm);
    // The middle of the face, clear of its silhouette.
    const cv::Mat middle = shown(cv::Rect(shown.cols / 2 - 20, shown.rows / 2 - 20, 40, 40));
    const double error = std::abs(cv::mean(middle)[0] - face_mm);
    if (k == 1) {
      EXPECT_LT(error, kStride + 1.0) << "more than one frame behind at the start";
    } else {
      EXPECT_LT(error, 0.25 * kStride) << "frame " << k;
    }
  }
}

}  // namespace
}  // namespace lenslet::sim

// The kiosk's framing (scale = "fill", anchor = "auto") on its demo subject,
// the built-in "visitor" scene: head and shoulders fill the lens array, and
// the top of the head is not cut. The EIA's central view (the pixel behind
// each lens's centre) shows what a viewer straight in front sees, one pixel
// per lens.

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/optics/display_mapping.h"
#include "pipeline/render/frame_renderer.h"
#include "pipeline/render/thread_pool.h"
#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet {
namespace {

// Lenses whose central pixel shows the subject (anything but the
// background's black), as a lensesY x lensesX mask.
cv::Mat centralFootprint(const cv::Mat& eia, const DisplayGeometry& display) {
  const int n = eia.cols / display.lensesX();
  cv::Mat mask(display.lensesY(), display.lensesX(), CV_8UC1, cv::Scalar(0));
  for (int j = 0; j < display.lensesY(); ++j) {
    for (int i = 0; i < display.lensesX(); ++i) {
      const cv::Vec3b c = eia.at<cv::Vec3b>(j * n + n / 2, i * n + n / 2);
      mask.at<uint8_t>(j, i) = (c[0] | c[1] | c[2]) != 0 ? 255 : 0;
    }
  }
  return mask;
}

TEST(VisitorFraming, HeadAndShouldersFillTheArrayUncut) {
  auto scene = sim::builtinScene("visitor");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto kinect = sim::defaultKinect2SimSpec();
  ASSERT_TRUE(kinect.ok()) << kinect.error().message;
  ThreadPool pool(2);
  sim::SimulatedKinect2 camera(*scene, *kinect, pool.threadCount());
  const RgbdFrame frame = camera.capture(0.0, 1);

  const DisplaySpec display;  // 30 x 30 lenses
  const MappingSpec kiosk;    // fill, auto, 0.5-2 m: the shipped defaults
  ASSERT_EQ(kiosk.scale, ScaleMode::Fill);
  ASSERT_EQ(kiosk.anchor, AnchorMode::Auto);
  FrameRenderer renderer(display, kiosk, MeshSpec{}, RenderSpec{}, pool);
  cv::Mat eia;
  renderer.render(frame, ModelMethod::PolygonOutline, 43.0, eia);
  const cv::Mat footprint = centralFootprint(eia, renderer.display());
  const cv::Rect box = cv::boundingRect(footprint);
  const int lenses = renderer.display().lensesX();
  ASSERT_GT(box.area(), 0);
  // The hair's top is inside the array with at least a lens to spare, and
  // near the top: the head is framed, not the belly.
  EXPECT_GE(box.y, 1) << "the top of the head is cut";
  EXPECT_LE(box.y, lenses / 5) << "the subject starts low in the array";
  // The shoulders fill most of the width without leaving the array.
  EXPECT_GE(box.x, 1) << "a shoulder is cut";
  EXPECT_LE(box.x + box.width, lenses - 1) << "a shoulder is cut";
  EXPECT_GE(box.width, 0.6 * lenses) << "the subject is small in the array";
  // The head (the top fifth of the footprint) is about a third of the array
  // wide: a face, not a speck.
  int head_width = 0;
  for (int j = box.y; j < box.y + std::max(1, box.height / 5); ++j) {
    head_width = std::max(head_width, cv::countNonZero(footprint.row(j)));
  }
  EXPECT_GE(head_width, lenses / 4);
}

// The head sways (12 mm, 0.25 Hz) in front of still shoulders. The framing
// follows it with the kiosk's smoothing: the scale stays within 1 %, the
// anchor moves by less than the sway and without jumps.
TEST(VisitorFraming, TheFramingStaysSteadyWhileTheHeadSways) {
  auto scene = sim::builtinScene("visitor");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto kinect = sim::defaultKinect2SimSpec();
  ASSERT_TRUE(kinect.ok()) << kinect.error().message;
  kinect->render_color = false;
  sim::SimulatedKinect2 camera(*scene, *kinect, 2);
  const MappingSpec kiosk;
  const DisplayGeometry display{DisplaySpec{}};
  const DepthRayTable rays(camera.capture(0.0, 1).camera.depth);
  std::optional<DisplayMapping> previous;
  std::vector<double> scales;
  double largest_step_mm = 0;
  // Two seconds, a frame every quarter: the head goes out and back.
  for (int k = 0; k < 9; ++k) {
    const RgbdFrame frame = camera.capture(k / 4.0, static_cast<uint64_t>(k + 1));
    const auto stats = measureSubject(frame.depth_mm, rays, kiosk);
    ASSERT_TRUE(stats.has_value());
    const DisplayMapping m =
        computeMapping(kiosk, display, stats, frame.camera.depth.fx, 43.0, previous);
    if (previous) {
      largest_step_mm = std::max(largest_step_mm, std::abs(m.anchor_mm.x - previous->anchor_mm.x));
    }
    scales.push_back(m.scale);
    previous = m;
  }
  const auto [lo, hi] = std::minmax_element(scales.begin(), scales.end());
  EXPECT_LT((*hi - *lo) / *lo, 0.01) << *lo << " .. " << *hi;
  EXPECT_LT(largest_step_mm, 12.0);
}

}  // namespace
}  // namespace lenslet

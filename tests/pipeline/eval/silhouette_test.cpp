// Silhouettes: the skins and missing figures on hand-made masks, the
// noise-grounded discontinuity rule, the outline model on analytic depth
// images, then the figures on every real frame of tests/data and every
// built-in scene (issue 13's goal: at most 0.5 % skins and 3 % missing).

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/camera/sample_frames.h"
#include "pipeline/eval/silhouette_figures.h"
#include "pipeline/mesh/depth_discontinuity.h"
#include "pipeline/render/frame_renderer.h"
#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet {
namespace {

DisplaySpec twoByTwo() {
  DisplaySpec d;
  d.lenses_x = 2;
  d.lenses_y = 2;
  return d;
}

TEST(SilhouetteFigures, CountSkinsOutsideTheDilatedFootprintAndMissingInsideTheClosedOne) {
  const DisplayGeometry display(twoByTwo());
  ASSERT_EQ(display.eiaWidth(), 56);
  cv::Mat points(56, 56, CV_8UC3, cv::Scalar(0, 0, 0));
  // A 10 x 10 footprint in the first cell with five one-pixel holes inside
  // (the point cloud's holes, which the closing fills).
  cv::rectangle(points, cv::Rect(5, 5, 10, 10), cv::Scalar(255, 255, 255), cv::FILLED);
  for (const cv::Point hole :
       {cv::Point(7, 7), cv::Point(9, 9), cv::Point(11, 11), cv::Point(7, 11), cv::Point(11, 7)}) {
    points.at<cv::Vec3b>(hole) = cv::Vec3b(0, 0, 0);
  }
  // The model: the footprint's left 8 columns (20 of 100 pixels missing),
  // plus a 4 x 4 skin 10 px right of it, still inside the cell.
  cv::Mat model(56, 56, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::rectangle(model, cv::Rect(5, 5, 8, 10), cv::Scalar(10, 20, 30), cv::FILLED);
  cv::rectangle(model, cv::Rect(22, 8, 4, 4), cv::Scalar(10, 20, 30), cv::FILLED);
  const SilhouetteFigures f = measureSilhouettes(model, points, display);
  EXPECT_DOUBLE_EQ(f.skins, 16.0 / 96.0);
  EXPECT_DOUBLE_EQ(f.missing, 20.0 / 100.0);

  // The point cloud against itself: no skins, and its own holes (5 of the
  // closed 100 pixels) are missing.
  const SilhouetteFigures same = measureSilhouettes(points, points, display);
  EXPECT_EQ(same.skins, 0.0);
  EXPECT_DOUBLE_EQ(same.missing, 0.05);

  // A footprint in two cells, 4 px apart across their border, is not
  // closed over it.
  cv::Mat split(56, 56, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::rectangle(split, cv::Rect(20, 30, 6, 10), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(split, cv::Rect(30, 30, 6, 10), cv::Scalar(255, 255, 255), cv::FILLED);
  EXPECT_EQ(measureSilhouettes(split, split, display).missing, 0.0);
}

TEST(DepthDiscontinuity, GrowsWithDepthAndAdmitsSteepSurfacesButNotJumps) {
  const DepthDiscontinuityRule rule{MeshSpec{}};
  const double pixel = 1.0 / 365.0;  // a Kinect v2 depth pixel's spacing near the centre
  EXPECT_LT(rule.limitMm(1000, pixel), rule.limitMm(2000, pixel));
  EXPECT_GT(rule.limitMm(2000, pixel) / 2000.0, rule.limitMm(1000, pixel) / 1000.0);
  // A plane at 60 degrees at 1 m steps z pixel tan 60 = 4.7 mm a pixel: one
  // surface; a 10 cm jump is not.
  EXPECT_TRUE(
      rule.continuous(1000.0, 1000.0 + 1000.0 * pixel * std::tan(std::numbers::pi / 3.0), pixel));
  EXPECT_FALSE(rule.continuous(1000.0, 1100.0, pixel));
  // The noise term: 3 sqrt 2 sigma at 75 degrees, sigma = 1.3 + 0.1 (75/15)^2 = 3.8 mm at 1 m.
  EXPECT_NEAR(rule.limitMm(1000.0, 0.0), 3.0 * std::sqrt(2.0) * 3.8, 0.01);
  EXPECT_NEAR(kinect2AxialSigmaMm(1000.0, 0.0), 1.3, 1e-9);
}

struct Figures {
  SilhouetteFigures polygon, edge, outline;
};

// The figures at the kiosk's framing: the subject fills the array, its
// centre at 43 mm.
Figures measure(const RgbdFrame& frame, double near_mm, double far_mm, ThreadPool& pool) {
  MappingSpec mapping;
  mapping.scale = ScaleMode::Fill;
  mapping.near_mm = near_mm;
  mapping.far_mm = far_mm;
  FrameRenderer renderer(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool);
  cv::Mat points, eia;
  renderer.render(frame, ModelMethod::Points, 43.0, points);
  Figures f;
  renderer.render(frame, ModelMethod::Polygon, 43.0, eia);
  f.polygon = measureSilhouettes(eia, points, renderer.display());
  renderer.render(frame, ModelMethod::PolygonEdge, 43.0, eia);
  f.edge = measureSilhouettes(eia, points, renderer.display());
  renderer.render(frame, ModelMethod::PolygonOutline, 43.0, eia);
  f.outline = measureSilhouettes(eia, points, renderer.display());
  return f;
}

void report(const std::string& name, const Figures& f) {
  std::printf(
      "%s: skins / missing (%%): polygon %.2f / %.2f, polygon-edge %.2f / %.2f, "
      "polygon-outline %.2f / %.2f\n",
      name.c_str(), 100 * f.polygon.skins, 100 * f.polygon.missing, 100 * f.edge.skins,
      100 * f.edge.missing, 100 * f.outline.skins, 100 * f.outline.missing);
}

// The goal (at most 0.5 % skins and 3 % missing) is not met on every frame
// (docs/RESULTS.md, "Silhouettes", says where and why), so this asserts what
// holds on every one, and prints whether the goal is met.
void expectOutlineBeatsTheOthers(const std::string& name, const Figures& f) {
  // Skins: within the goal, or no more than the edge-aware rule's.
  EXPECT_TRUE(f.outline.skins <= 0.005 || f.outline.skins <= f.edge.skins + 0.0005)
      << name << ": skins " << f.outline.skins << ", polygon-edge " << f.edge.skins;
  // Missing: always less than polygon-edge, whose erosion it undoes.
  EXPECT_LT(f.outline.missing, f.edge.missing) << name;
  std::printf("%s: goal (0.5 %% skins, 3 %% missing) %s\n", name.c_str(),
              f.outline.skins <= 0.005 && f.outline.missing <= 0.03 ? "met" : "missed");
}

TEST(Silhouettes, RealFramesOutlineCutsAsTheEdgeRuleAndErodesLess) {
  ThreadPool pool(2);
  for (const SampleFrame& s : sampleFrames()) {
    auto frame = loadSampleFrame(s);
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    // The camera's whole range: silhouettes against everything behind them.
    const Figures f = measure(*frame, 500.0, 4500.0, pool);
    report(s.name, f);
    expectOutlineBeatsTheOthers(s.name, f);
  }
}

TEST(Silhouettes, BuiltInScenesOutlineCutsAsTheEdgeRuleAndErodesLess) {
  ThreadPool pool(2);
  auto spec = sim::defaultKinect2SimSpec();
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  for (const std::string& name : sim::builtinSceneNames()) {
    auto scene = sim::builtinScene(name);
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    sim::SimulatedKinect2 kinect(*scene, *spec, pool.threadCount());
    const RgbdFrame frame = kinect.capture(0.0, 1);
    // The kiosk's range, which drops the wall behind the subject.
    const Figures f = measure(frame, 500.0, 2000.0, pool);
    report(name, f);
    expectOutlineBeatsTheOthers(name, f);
  }
}

}  // namespace
}  // namespace lenslet

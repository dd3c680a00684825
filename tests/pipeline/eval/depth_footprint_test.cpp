// The depth pixels' own footprint on the EIA, and the silhouette figures
// against it: hand-counted masks, and a patch of a plane whose mesh covers
// exactly what its pixels cover.

#include "pipeline/eval/depth_footprint.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/eval/silhouette_figures.h"
#include "pipeline/render/frame_renderer.h"
#include "tests/support/synthetic_frames.h"

namespace lenslet {
namespace {

TEST(DepthFootprint, FiguresCountWithOnePixelOfTolerance) {
  DisplaySpec spec;
  spec.lenses_x = 2;
  spec.lenses_y = 2;
  const DisplayGeometry display(spec);
  cv::Mat footprint(56, 56, CV_8UC1, cv::Scalar(0));
  footprint(cv::Rect(5, 5, 10, 10)).setTo(255);
  // The model: the footprint's left 8 columns, plus a 4 x 4 skin far from
  // it, plus a one-pixel fringe on its top (within the tolerance).
  cv::Mat model(56, 56, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::rectangle(model, cv::Rect(5, 4, 8, 11), cv::Scalar(10, 20, 30), cv::FILLED);
  cv::rectangle(model, cv::Rect(22, 8, 4, 4), cv::Scalar(10, 20, 30), cv::FILLED);
  const SilhouetteFigures f = measureSilhouettesAgainstFootprint(model, footprint, display);
  EXPECT_DOUBLE_EQ(f.skins, 16.0 / (88.0 + 16.0));
  // Eroded by 1 px the footprint is columns 6-13, rows 6-13: the model
  // leaves column 13 unlit.
  EXPECT_DOUBLE_EQ(f.missing, 8.0 / 64.0);
  EXPECT_THROW(measureSilhouettesAgainstFootprint(model, cv::Mat(56, 56, CV_8UC3), display),
               std::invalid_argument);
}

struct Patch {
  cv::Mat tiles, outline, edge;
  DisplayGeometry display{DisplaySpec{}};
};

// A 60 x 40 pixel patch of a plane at 1 m (the rest without depth), at the
// kiosk's framing.
Patch renderPatch(ThreadPool& pool) {
  const Intrinsics depth = testing::kinectLikeDepth();
  RgbdFrame frame = testing::planeFrame(
      1000.0, [](double, double) { return cv::Vec3b(200, 180, 160); }, depth, depth);
  cv::Mat keep(frame.depth_mm.size(), CV_8UC1, cv::Scalar(0));
  keep(cv::Rect(depth.width / 2 - 30, depth.height / 2 - 20, 60, 40)).setTo(255);
  frame.depth_mm.setTo(0.0f, keep == 0);
  MappingSpec mapping;
  mapping.scale = ScaleMode::Fill;
  mapping.smoothing = 0.0;
  FrameRenderer renderer(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool);
  Patch p;
  const FrameResult r = renderer.render(frame, ModelMethod::PolygonOutline, 43.0, p.outline);
  renderer.render(frame, ModelMethod::PolygonEdge, 43.0, p.edge);
  p.tiles = depthFootprintMask(frame.depth_mm, DepthRayTable(frame.camera.depth), r.mapping,
                               mapping.near_mm, mapping.far_mm, renderer.display());
  return p;
}

TEST(DepthFootprint, APlanePatchsMeshCoversItsPixelsTiles) {
  ThreadPool pool(2);
  const Patch p = renderPatch(pool);
  ASSERT_GT(cv::countNonZero(p.tiles), 1000);
  // polygon-outline reaches the pixels' outer edges: no skin. What it
  // leaves unlit (1.7 %) are one-pixel seams on some lens-cell borders of
  // the ray-traced EIA, inside the surface, where the tiles are lit.
  const SilhouetteFigures outline =
      measureSilhouettesAgainstFootprint(p.outline, p.tiles, p.display);
  EXPECT_LT(outline.skins, 0.001);
  EXPECT_LT(outline.missing, 0.02);
  // polygon-edge stops at the outer pixels' centres, half a pixel short;
  // at this framing (about one EIA pixel per depth pixel) the measure's one
  // pixel of tolerance absorbs most of that.
  const SilhouetteFigures edge = measureSilhouettesAgainstFootprint(p.edge, p.tiles, p.display);
  EXPECT_GE(edge.missing, outline.missing);
}

}  // namespace
}  // namespace lenslet

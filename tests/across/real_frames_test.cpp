// The real RGB-D frames of tests/data render in every method, and at the
// paper's lateral scale the point cloud leaves far more holes than the mesh.

#include <cstdio>
#include <ostream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/render/frame_renderer.h"
#include "tests/support/sample_frame_params.h"

namespace lenslet {
namespace {

RgbdFrame load(const SampleFrame& f) {
  auto frame = loadSampleFrame(f);
  EXPECT_TRUE(frame.ok()) << (frame.ok() ? "" : frame.error().message);
  return std::move(frame).value();
}

// Fraction of pixels under the lens array that nothing lit.
double emptyFraction(const cv::Mat& eia) {
  size_t empty = 0;
  for (int y = 0; y < eia.rows; ++y) {
    for (int x = 0; x < eia.cols; ++x) {
      empty += eia.at<cv::Vec3b>(y, x) == cv::Vec3b(0, 0, 0);
    }
  }
  return static_cast<double>(empty) / static_cast<double>(eia.total());
}

class RealFrames : public ::testing::TestWithParam<SampleFrame> {};

TEST_P(RealFrames, RenderInEveryMethodAndThePointCloudHasFarMoreHoles) {
  const RgbdFrame frame = load(GetParam());
  ThreadPool pool(2);
  MappingSpec mapping;
  mapping.scale = ScaleMode::Paper;
  mapping.near_mm = 400;
  mapping.far_mm = 10000;  // the whole scene, so that empty pixels are holes, not clipping
  FrameRenderer renderer(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool);
  double empty[3] = {};
  const ModelMethod methods[] = {ModelMethod::Polygon, ModelMethod::PolygonEdge,
                                 ModelMethod::Points};
  for (int m = 0; m < 3; ++m) {
    cv::Mat eia;
    const FrameResult r = renderer.render(frame, methods[m], 43.0, eia);
    ASSERT_TRUE(r.had_depth);
    ASSERT_EQ(eia.cols, 840);
    empty[m] = emptyFraction(eia);
    // Something of the subject is on the display, and its CIIR is not blank.
    EXPECT_LT(empty[m], 0.95) << "method " << m;
    const cv::Mat ciir = reconstructCiir(eia, renderer.display(), 43.0, &pool);
    EXPECT_GT(cv::mean(ciir)[0] + cv::mean(ciir)[1] + cv::mean(ciir)[2], 10.0);
    if (methods[m] != ModelMethod::Points) {
      EXPECT_GT(r.triangles, 10000u);
    } else {
      EXPECT_GT(r.points, 10000u);
    }
  }
  std::printf(
      "%s at the paper's scale: empty fraction polygon %.4f, polygon-edge %.4f, points %.4f\n",
      GetParam().name, empty[0], empty[1], empty[2]);
  // Far below: at most half, and at least 8 % of the array's pixels apart.
  // (The polygon's own empty pixels are the frame's missing depth.)
  EXPECT_LT(empty[0] * 2.0, empty[2]);
  EXPECT_GT(empty[2] - empty[0], 0.08);
}

INSTANTIATE_TEST_SUITE_P(TestData, RealFrames, sampleFrameParams(), sampleFrameTestName);

}  // namespace
}  // namespace lenslet

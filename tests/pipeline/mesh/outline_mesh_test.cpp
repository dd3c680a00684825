// The polygon-outline model on analytic depth images: its outline reaches
// the valid pixels' footprint (half a pixel beyond the outer centres), it
// never bridges a depth jump, and it keeps a steep, noisy but continuous
// surface whole.

#include "pipeline/mesh/outline_mesh.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "pipeline/mesh/depth_discontinuity.h"

namespace lenslet {
namespace {

Intrinsics camera() {
  Intrinsics k;
  k.width = 40;
  k.height = 30;
  k.fx = k.fy = 365.0;
  k.cx = 19.5;
  k.cy = 14.5;
  return k;
}

// The identity map (display = camera frame with y and z flipped), so that
// positions read back as camera coordinates.
DisplayMapping identity() {
  DisplayMapping m;
  m.anchor_mm = {0, 0, 0};
  m.scale = 1.0;
  m.depth_scale = 1.0;
  m.central_depth_mm = 0.0;
  return m;
}

MappingSpec range() {
  MappingSpec r;
  r.near_mm = 100;
  r.far_mm = 5000;
  return r;
}

// Camera-frame extent of the kept triangles' vertices.
struct Extent {
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
};
Extent keptExtent(const GridMesh& mesh, const DisplayMapping& map, double z_lo = 0,
                  double z_hi = 1e9) {
  Extent e;
  for (const uint32_t i : mesh.keptTriangles()) {
    const Vec3 p = map.toCamera(mesh.vertex(i));
    if (p.z < z_lo || p.z > z_hi) {
      continue;
    }
    e.x_lo = std::min(e.x_lo, p.x / p.z);
    e.x_hi = std::max(e.x_hi, p.x / p.z);
    e.y_lo = std::min(e.y_lo, p.y / p.z);
    e.y_hi = std::max(e.y_hi, p.y / p.z);
  }
  return e;
}

double pixelX(double u) {
  return (u - 19.5) / 365.0;
}
double pixelY(double v) {
  return (v - 14.5) / 365.0;
}

TEST(OutlineMesh, AnIsolatedPatchReachesItsPixelsFootprint) {
  const Intrinsics k = camera();
  const DepthRayTable rays(k);
  cv::Mat depth(k.height, k.width, CV_32FC1, cv::Scalar(0));
  depth(cv::Rect(10, 8, 12, 9)).setTo(1000.0f);  // columns 10..21, rows 8..16
  GridMesh plain, outline;
  buildGridMesh(depth, rays, identity(), range(), false, MeshSpec{}, plain);
  buildOutlineMesh(depth, rays, identity(), range(), MeshSpec{}, outline);
  // The paper's mesh stops at the outer pixel centres, 11 x 8 cells.
  EXPECT_EQ(plain.triangleCount(), 2u * 11 * 8);
  const Extent p = keptExtent(plain, identity());
  EXPECT_NEAR(p.x_lo, pixelX(10), 1e-9);
  EXPECT_NEAR(p.x_hi, pixelX(21), 1e-9);
  // The outline reaches half a pixel further on every side.
  const Extent o = keptExtent(outline, identity());
  EXPECT_NEAR(o.x_lo, pixelX(9.5), 1e-6);
  EXPECT_NEAR(o.x_hi, pixelX(21.5), 1e-6);
  EXPECT_NEAR(o.y_lo, pixelY(7.5), 1e-6);
  EXPECT_NEAR(o.y_hi, pixelY(16.5), 1e-6);
  EXPECT_GT(outline.triangleCount(), plain.triangleCount());
  // And at the patch's depth: nothing was invented elsewhere.
  for (const uint32_t i : outline.keptTriangles()) {
    EXPECT_NEAR(identity().toCamera(outline.vertex(i)).z, 1000.0, 1e-3);
  }
}

TEST(OutlineMesh, ALonePixelBecomesASplatOfItsFootprint) {
  const Intrinsics k = camera();
  const DepthRayTable rays(k);
  cv::Mat depth(k.height, k.width, CV_32FC1, cv::Scalar(0));
  depth.at<float>(12, 20) = 1500.0f;
  GridMesh plain, outline;
  buildGridMesh(depth, rays, identity(), range(), false, MeshSpec{}, plain);
  buildOutlineMesh(depth, rays, identity(), range(), MeshSpec{}, outline);
  EXPECT_EQ(plain.triangleCount(), 0u);
  EXPECT_EQ(outline.triangleCount(), 6u);  // the six grid triangles around the vertex
  const Extent o = keptExtent(outline, identity());
  EXPECT_NEAR(o.x_lo, pixelX(19.5), 1e-6);
  EXPECT_NEAR(o.x_hi, pixelX(20.5), 1e-6);
}

TEST(OutlineMesh, NeverBridgesADepthJumpAndExtendsBothSidesToIt) {
  const Intrinsics k = camera();
  const DepthRayTable rays(k);
  cv::Mat depth(k.height, k.width, CV_32FC1, cv::Scalar(1300));
  depth(cv::Rect(0, 0, 20, k.height)).setTo(1000.0f);  // near: columns 0..19
  GridMesh plain, outline;
  buildGridMesh(depth, rays, identity(), range(), false, MeshSpec{}, plain);
  buildOutlineMesh(depth, rays, identity(), range(), MeshSpec{}, outline);
  // The paper's mesh has the skin: one column of cells spanning 300 mm.
  const auto span = [](const GridMesh& m) {
    double worst = 0;
    const auto t = m.keptTriangles();
    for (size_t i = 0; i < t.size(); i += 3) {
      const double a = m.vertex(t[i]).z, b = m.vertex(t[i + 1]).z, c = m.vertex(t[i + 2]).z;
      worst = std::max(worst, std::max({a, b, c}) - std::min({a, b, c}));
    }
    return worst;
  };
  EXPECT_NEAR(span(plain), 300.0, 1e-3);
  EXPECT_LT(span(outline), 1e-3);
  // Each side reaches the pixel border between columns 19 and 20.
  EXPECT_NEAR(keptExtent(outline, identity(), 999, 1001).x_hi, pixelX(19.5), 1e-6);
  EXPECT_NEAR(keptExtent(outline, identity(), 1299, 1301).x_lo, pixelX(19.5), 1e-6);
}

TEST(OutlineMesh, KeepsASteepNoisySurfaceWhole) {
  const Intrinsics k = camera();
  const DepthRayTable rays(k);
  // A plane turned 60 degrees about the vertical axis, through (0, 0, 1000),
  // with the Kinect's noise at that angle.
  const double theta = 60.0 * std::numbers::pi / 180.0;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, kinect2AxialSigmaMm(1000.0, theta));
  cv::Mat depth(k.height, k.width, CV_32FC1);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      // Z = 1000 + X tan(theta) with X = Z x_ray: Z = 1000 / (1 - x_ray tan(theta)).
      const double z = 1000.0 / (1.0 - rays.ray(u, v).x * std::tan(theta));
      depth.at<float>(v, u) = static_cast<float>(z + noise(rng));
    }
  }
  GridMesh outline;
  buildOutlineMesh(depth, rays, identity(), range(), MeshSpec{}, outline);
  EXPECT_EQ(outline.triangleCount(), outline.gridTriangleCount());
}

}  // namespace
}  // namespace lenslet

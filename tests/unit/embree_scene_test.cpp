// The ray-tracing scene: dropped triangles are transparent, and refitting the
// fixed-topology grid gives the same image as building it afresh.

#include "pipeline/render/embree_scene.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pipeline/render/frame_renderer.h"
#include "tests/support/synthetic_frames.h"

namespace lenslet {
namespace {

// One 2 x 2 block of the grid: vertices (0,0) (1,0) / (0,1) (1,1) at z = 10,
// spanning x, y in [0, 10]; triangle 0 = (V1, V2, V4) covers the corner at
// the origin, triangle 1 = (V2, V3, V4) the opposite one.
GridMesh oneBlock(float z) {
  GridMesh m;
  m.width = 2;
  m.height = 2;
  m.positions = {0, 0, z, 10, 0, z, 0, 10, z, 10, 10, z, 0};
  m.vertex_valid = {1, 1, 1, 1};
  m.triangles = {0, 1, 2, 1, 3, 2};
  m.triangle_kept = {1, 1};
  m.kept_count = 2;
  m.bounds.extend({0, 0, z});
  m.bounds.extend({10, 10, z});
  return m;
}

TEST(RayScene, DroppedTrianglesAreTransparentAndRefitsFollowTheMask) {
  RayScene scene(1, BuildQuality::Refit);
  GridMesh mesh = oneBlock(10);
  mesh.triangle_kept = {1, 0};
  mesh.kept_count = 1;
  scene.setMesh(mesh);
  EXPECT_FALSE(scene.lastUpdateWasRefit());
  uint32_t prim = 99;
  // Straight down onto (2, 2) (triangle 0) and (8, 8) (triangle 1).
  EXPECT_NEAR(scene.intersect1(2, 2, 20, 0, 0, -1, 0, 100, &prim), 10.0f, 1e-5);
  EXPECT_EQ(prim, 0u);
  EXPECT_TRUE(std::isinf(scene.intersect1(8, 8, 20, 0, 0, -1, 0, 100)));

  // Same arrays, new mask and new depth: a refit, and the other triangle shows.
  mesh.triangle_kept = {0, 1};
  for (int k = 0; k < 4; ++k) {
    mesh.positions[3 * k + 2] = 5;
  }
  scene.setMesh(mesh);
  EXPECT_TRUE(scene.lastUpdateWasRefit());
  EXPECT_TRUE(std::isinf(scene.intersect1(2, 2, 20, 0, 0, -1, 0, 100)));
  EXPECT_NEAR(scene.intersect1(8, 8, 20, 0, 0, -1, 0, 100, &prim), 15.0f, 1e-5);
  EXPECT_EQ(prim, 1u);
}

TEST(RayScene, PacketsAgreeWithSingleRays) {
  RayScene scene(1, BuildQuality::Low);
  GridMesh mesh = oneBlock(10);
  scene.setMesh(mesh);
  RayPacket16 rays;
  HitPacket16 hits;
  for (int k = 0; k < 16; ++k) {
    rays.valid[k] = k == 5 ? 0 : -1;  // one lane switched off
    rays.org_x[k] = -2.0f + k;        // lanes 0, 1 and 13..15 miss the block
    rays.org_y[k] = 3.0f;
    rays.org_z[k] = 20.0f;
    rays.dir_x[k] = 0;
    rays.dir_y[k] = 0;
    rays.dir_z[k] = -1;
    rays.tnear[k] = 0;
    rays.tfar[k] = 100;
  }
  scene.intersect(rays, hits);
  for (int k = 0; k < 16; ++k) {
    const float single = scene.intersect1(rays.org_x[k], 3, 20, 0, 0, -1, 0, 100);
    if (k == 5) {
      EXPECT_TRUE(std::isinf(hits.t[k]));
    } else if (std::isinf(single)) {
      EXPECT_TRUE(std::isinf(hits.t[k])) << "lane " << k;
    } else {
      EXPECT_NEAR(hits.t[k], single, 1e-5) << "lane " << k;
    }
  }
}

TEST(RayScene, RefittedFrameEqualsAFreshBuild) {
  const auto tex = [](double x, double y) {
    return cv::Vec3b(static_cast<uint8_t>(128 + 100 * std::sin(x / 20)),
                     static_cast<uint8_t>(128 + 100 * std::cos(y / 25)), 90);
  };
  const Intrinsics cam = testing::kinectLikeDepth();
  const RgbdFrame first = testing::planeFrame(1000.0, tex, cam, cam);
  const RgbdFrame second = testing::heightFieldFrame(
      [](double x, double y) { return 950.0 + 60.0 * std::sin(x / 70.0) * std::cos(y / 50.0); },
      tex, cam);
  ThreadPool pool(2);
  MappingSpec mapping;
  mapping.anchor = AnchorMode::Fixed;
  mapping.scale = ScaleMode::Fixed;
  mapping.fixed_scale = 0.15;
  FrameRenderer refitting(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool);
  FrameRenderer fresh(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool);
  cv::Mat a, b;
  refitting.render(first, ModelMethod::Polygon, 43.0, a);
  refitting.render(second, ModelMethod::PolygonEdge, 43.0, a);  // refits onto new depth and mask
  fresh.render(second, ModelMethod::PolygonEdge, 43.0, b);
  ASSERT_EQ(a.size(), b.size());
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0);
}

}  // namespace
}  // namespace lenslet

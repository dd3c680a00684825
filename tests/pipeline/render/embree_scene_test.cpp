// The ray-tracing scene: dropped triangles are transparent, and refitting the
// fixed-topology grid gives the same image as building it afresh.

#include "pipeline/render/embree_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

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
  int hit_lanes = 0;
  for (int k = 0; k < 16; ++k) {
    const float single = scene.intersect1(rays.org_x[k], 3, 20, 0, 0, -1, 0, 100);
    if (k == 5) {
      EXPECT_TRUE(std::isinf(hits.t[k]));
    } else if (std::isinf(single)) {
      EXPECT_TRUE(std::isinf(hits.t[k])) << "lane " << k;
    } else {
      EXPECT_NEAR(hits.t[k], single, 1e-5) << "lane " << k;
      ++hit_lanes;
    }
  }
  // x = 0 .. 10 hits the block: lanes 2 .. 12 less the switched-off lane 5.
  EXPECT_EQ(hit_lanes, 10);
}

// Lanes switched off may hold anything (here NaN, or a ray that would hit):
// on every kernel family the CPU offers they are neither traced nor
// reported, and the live lanes hit as single rays do. On CPUs without
// 16-wide packets Embree's stream fallback ignores the valid mask, so a
// garbage lane used to reach an assertion in its AVX2 kernels.
TEST(RayScene, SwitchedOffLanesAreNeverTracedOnAnyIsa) {
  std::vector<EmbreeIsa> families = embreeIsasOfThisCpu();
  families.insert(families.begin(), EmbreeIsa::Auto);
  GridMesh mesh = oneBlock(10);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (EmbreeIsa isa : families) {
    SCOPED_TRACE(std::string(embreeIsaName(isa)));
    RayScene scene(1, BuildQuality::Low, isa);
    scene.setMesh(mesh);
    RayPacket16 rays;
    HitPacket16 hits;
    for (int k = 0; k < 16; ++k) {
      const bool live = k % 3 != 0;
      rays.valid[k] = live ? -1 : 0;
      rays.org_x[k] = live ? 0.5f + 0.6f * static_cast<float>(k) : (k % 2 ? nan : 5.0f);
      rays.org_y[k] = live ? 3.0f : (k % 2 ? nan : 5.0f);
      rays.org_z[k] = live ? 20.0f : (k % 2 ? nan : 20.0f);
      rays.dir_x[k] = k % 2 && !live ? nan : 0.0f;
      rays.dir_y[k] = 0.0f;
      rays.dir_z[k] = -1.0f;
      rays.tnear[k] = 0.0f;
      rays.tfar[k] = 100.0f;
    }
    scene.intersect(rays, hits);
    int live_hits = 0;
    for (int k = 0; k < 16; ++k) {
      if (rays.valid[k] == 0) {
        EXPECT_TRUE(std::isinf(hits.t[k])) << "switched-off lane " << k << " was traced";
        continue;
      }
      uint32_t prim = 99;
      const float single = scene.intersect1(rays.org_x[k], 3, 20, 0, 0, -1, 0, 100, &prim);
      ASSERT_FALSE(std::isinf(single)) << "lane " << k;
      EXPECT_NEAR(hits.t[k], single, 1e-5) << "lane " << k;
      EXPECT_EQ(hits.prim[k], prim) << "lane " << k;
      ++live_hits;
    }
    EXPECT_EQ(live_hits, 10);
  }
}

TEST(RayScene, PacketsGoToEmbreeAtTheFamilysNativeWidth) {
  for (EmbreeIsa isa : embreeIsasOfThisCpu()) {
    RayScene scene(1, BuildQuality::Low, isa);
    const int expected = isa == EmbreeIsa::Avx512 ? 16 : isa == EmbreeIsa::Sse42 ? 4 : 8;
    EXPECT_EQ(scene.nativePacketWidth(), expected) << embreeIsaName(isa);
  }
}

TEST(RayScene, RefusesAnIsaTheCpuLacks) {
  const std::vector<EmbreeIsa> offered = embreeIsasOfThisCpu();
  for (EmbreeIsa isa : {EmbreeIsa::Sse42, EmbreeIsa::Avx, EmbreeIsa::Avx2, EmbreeIsa::Avx512}) {
    if (std::find(offered.begin(), offered.end(), isa) != offered.end()) {
      continue;
    }
    try {
      RayScene scene(1, BuildQuality::Low, isa);
      ADD_FAILURE() << "a scene on " << embreeIsaName(isa) << " was made on a CPU without it";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(embreeIsaName(isa))), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("not offered by this CPU"), std::string::npos)
          << e.what();
    }
    return;
  }
  GTEST_SKIP() << "this CPU offers every Embree family";
}

TEST(EmbreeIsa, NamesRoundTrip) {
  for (EmbreeIsa isa :
       {EmbreeIsa::Auto, EmbreeIsa::Sse42, EmbreeIsa::Avx, EmbreeIsa::Avx2, EmbreeIsa::Avx512}) {
    EXPECT_EQ(embreeIsaFromName(embreeIsaName(isa)), isa);
  }
  EXPECT_FALSE(embreeIsaFromName("avx3").has_value());
  EXPECT_TRUE(cpuOffersEmbreeIsa(EmbreeIsa::Auto));
}

// A smooth texture and a wavy surface about 1 m away, mapped with a fixed
// scale, rendered by Embree (the frame renderer's default is the
// height-field tracer, which these tests are not about).
cv::Vec3b wavyTexture(double x, double y) {
  return cv::Vec3b(static_cast<uint8_t>(128 + 100 * std::sin(x / 20)),
                   static_cast<uint8_t>(128 + 100 * std::cos(y / 25)), 90);
}

RgbdFrame wavySurface() {
  return testing::heightFieldFrame(
      [](double x, double y) { return 950.0 + 60.0 * std::sin(x / 70.0) * std::cos(y / 50.0); },
      wavyTexture, testing::kinectLikeDepth());
}

MappingSpec fixedScaleMapping() {
  MappingSpec mapping;
  mapping.anchor = AnchorMode::Fixed;
  mapping.scale = ScaleMode::Fixed;
  mapping.fixed_scale = 0.15;
  return mapping;
}

RenderSpec embreeSpec() {
  RenderSpec spec;
  spec.tracer = Tracer::Embree;
  return spec;
}

TEST(RayScene, RefittedFrameEqualsAFreshBuild) {
  const Intrinsics cam = testing::kinectLikeDepth();
  const RgbdFrame first = testing::planeFrame(1000.0, wavyTexture, cam, cam);
  const RgbdFrame second = wavySurface();
  ThreadPool pool(2);
  const MappingSpec mapping = fixedScaleMapping();
  FrameRenderer refitting(DisplaySpec{}, mapping, MeshSpec{}, embreeSpec(), pool);
  FrameRenderer fresh(DisplaySpec{}, mapping, MeshSpec{}, embreeSpec(), pool);
  cv::Mat a, b;
  refitting.render(first, ModelMethod::Polygon, 43.0, a);
  refitting.render(second, ModelMethod::PolygonEdge, 43.0, a);  // refits onto new depth and mask
  fresh.render(second, ModelMethod::PolygonEdge, 43.0, b);
  ASSERT_EQ(a.size(), b.size());
  // Two blank EIAs would agree too: most of the array must show the surface.
  cv::Mat gray;
  cv::cvtColor(b, gray, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(gray), static_cast<int>(0.5 * b.total()));
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0);
}

// Every kernel family renders the same EIA as Embree's own choice: the
// grid is traced watertight (ROBUST), so the families may differ only where
// a ray grazes a triangle edge, in a few pixels at most.
TEST(RayScene, EveryIsaRendersTheSameEia) {
  const RgbdFrame frame = wavySurface();
  ThreadPool pool(2);
  const MappingSpec mapping = fixedScaleMapping();
  for (Pickup pickup : {Pickup::Orthoscopic, Pickup::Direct}) {
    RenderSpec spec = embreeSpec();
    spec.pickup = pickup;
    cv::Mat reference;
    FrameRenderer(DisplaySpec{}, mapping, MeshSpec{}, spec, pool)
        .render(frame, ModelMethod::PolygonEdge, 43.0, reference);
    cv::Mat gray;
    cv::cvtColor(reference, gray, cv::COLOR_BGR2GRAY);
    ASSERT_GT(cv::countNonZero(gray), static_cast<int>(0.5 * reference.total()));
    for (EmbreeIsa isa : embreeIsasOfThisCpu()) {
      spec.embree_isa = isa;
      cv::Mat eia;
      FrameRenderer(DisplaySpec{}, mapping, MeshSpec{}, spec, pool)
          .render(frame, ModelMethod::PolygonEdge, 43.0, eia);
      cv::Mat diff;
      cv::absdiff(eia, reference, diff);
      cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
      const int differing = cv::countNonZero(gray);
      // At most 1 pixel in 10,000 (70 of the 705,600).
      EXPECT_LE(differing, static_cast<int>(reference.total() / 10000))
          << embreeIsaName(isa) << (pickup == Pickup::Direct ? " direct" : " orthoscopic");
    }
  }
}

}  // namespace
}  // namespace lenslet

// The height-field tracer against Embree on the same meshes and rays:
// analytic and real frames, the three depth presets, both pickup modes, the
// polygon and polygon-edge models, and both builds of its loops.

#include "pipeline/render/height_field_tracer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/render/frame_renderer.h"
#include "pipeline/render/lens_rays.h"
#include "tests/support/sample_frame_params.h"
#include "tests/support/synthetic_frames.h"

namespace lenslet {
namespace {

// What "the same hit" allows. Pixels whose ray goes through a shared edge or
// vertex may get either triangle (the two tracers test them in a different
// order, and both accept a ray on the edge); a ray grazing a silhouette may
// fall either side in float. At most this fraction of the pixels may differ
// in triangle or hit/miss:
constexpr double kMaxMismatchFraction = 5e-4;
// Barycentrics of the same triangle agree to this (absolute) ...
constexpr float kBarycentricTolerance = 1e-3f;
// ... except on triangles that are tiny or seen almost edge-on (quantised
// depth, the skins of the polygon model), where barycentrics are
// ill-conditioned and float rounding moves them more: at most this fraction
// of the hit pixels. The hit points of every same-triangle pixel agree to
// kPointToleranceMm (measured: at most 0.002 mm, against cells of about
// 0.3-0.6 mm, except 0.024 mm on the long skins of the polygon model that
// direct pickup sees almost edge-on).
constexpr double kMaxLooseBarycentricFraction = 5e-3;
constexpr double kPointToleranceMm = 0.05;

struct Comparison {
  size_t pixels = 0, hits = 0, mismatches = 0, edge_swaps = 0, loose = 0;
  float max_du = 0;      // over the same-triangle pixels within kBarycentricTolerance
  double max_point = 0;  // hit-point distance over all same-triangle pixels, mm
};

// Compares two ray passes pixel by pixel; a different triangle whose hit
// point lies within `point_mm` of the other's is an edge swap (counted as a
// mismatch too, but reported apart).
Comparison compare(const std::vector<PixelHit>& a, const std::vector<PixelHit>& b,
                   const GridMesh& mesh) {
  Comparison c;
  c.pixels = a.size();
  auto point = [&](const PixelHit& h) {
    const uint32_t* t = &mesh.triangles[3 * static_cast<size_t>(h.prim)];
    return mesh.vertex(t[0]) * (1.0 - h.u - h.v) + mesh.vertex(t[1]) * h.u +
           mesh.vertex(t[2]) * h.v;
  };
  for (size_t i = 0; i < a.size(); ++i) {
    const bool ha = a[i].prim != PixelHit::kNoHit, hb = b[i].prim != PixelHit::kNoHit;
    c.hits += ha ? 1 : 0;
    if (ha != hb || a[i].prim != b[i].prim) {
      ++c.mismatches;
      if (ha && hb && norm(point(a[i]) - point(b[i])) < 0.01) {
        ++c.edge_swaps;
      }
      continue;
    }
    if (ha) {
      const float du = std::max(std::abs(a[i].u - b[i].u), std::abs(a[i].v - b[i].v));
      if (du > kBarycentricTolerance) {
        ++c.loose;
      } else {
        c.max_du = std::max(c.max_du, du);
      }
      c.max_point = std::max(c.max_point, norm(point(a[i]) - point(b[i])));
    }
  }
  return c;
}

// The height-field tracer's packet path (intersect(), 16 rays at a time)
// behind the default intersectLens, which hands it 4 x 4 tiles.
class PacketsOnly : public PacketTracer {
 public:
  explicit PacketsOnly(const HeightFieldTracer& t) : t_(t) {}
  bool empty() const override { return t_.empty(); }
  void intersect(const RayPacket16& rays, HitPacket16& hits) const override {
    t_.intersect(rays, hits);
  }

 private:
  const HeightFieldTracer& t_;
};

size_t droppedTriangles(const GridMesh& mesh) {
  return mesh.gridTriangleCount() - mesh.triangleCount();
}

// Renders `frame` with Embree, then traces the same mesh and rays with the
// height-field tracer in both builds of its loops, and compares every pixel.
void expectSameHits(const RgbdFrame& frame, const MappingSpec& mapping, const std::string& name,
                    bool packets_too = false) {
  static ThreadPool pool(2);
  const double presets[] = {32.0, 43.0, 53.0};
  const ModelMethod methods[] = {ModelMethod::Polygon, ModelMethod::PolygonEdge};
  const Pickup pickups[] = {Pickup::Orthoscopic, Pickup::Direct};
  std::vector<TracerLoops> loops = {TracerLoops::Baseline};
  if (tracerLoopsAvailable(TracerLoops::Avx2)) {
    loops.push_back(TracerLoops::Avx2);
  }
  for (const Pickup pickup : pickups) {
    RenderSpec spec;
    spec.pickup = pickup;
    spec.tracer = Tracer::Embree;
    FrameRenderer embree(DisplaySpec{}, mapping, MeshSpec{}, spec, pool);
    PolygonEiaRenderer own(embree.display(), spec);
    for (const ModelMethod method : methods) {
      for (const double z_c : presets) {
        cv::Mat eia;
        const FrameResult r = embree.render(frame, method, z_c, eia);
        ASSERT_TRUE(r.had_depth);
        const GridMesh& mesh = embree.mesh();
        // The frames are chosen so that the filter's work is exercised.
        EXPECT_GT(droppedTriangles(mesh), 100u);
        std::vector<PixelHit> first;
        for (const TracerLoops l : loops) {
          // The baseline build at the middle preset only: it gives the same
          // bits as the AVX2 one (checked), and the test is long enough.
          if (l == TracerLoops::Baseline && loops.size() > 1 && z_c != 43.0) {
            continue;
          }
          HeightFieldTracer tracer(l);
          tracer.setMesh(mesh);
          const EiaRenderStats s = own.trace(tracer, mesh, pool);
          EXPECT_EQ(s.rays_traced, r.render.rays_traced);
          const Comparison c = compare(embree.hits(), own.hits(), mesh);
          const std::string what =
              name + (pickup == Pickup::Direct ? " direct" : " ortho") +
              (method == ModelMethod::PolygonEdge ? " polygon-edge" : " polygon") + " z_c " +
              std::to_string(z_c) + " " + tracerLoopsName(l);
          std::printf(
              "%s: %zu hits of %zu pixels, %zu differ (%zu at shared edges); same triangle: "
              "max |du| %.2g, %zu beyond %.0e, hit points within %.3g mm\n",
              what.c_str(), c.hits, c.pixels, c.mismatches, c.edge_swaps, c.max_du, c.loose,
              static_cast<double>(kBarycentricTolerance), c.max_point);
          // Not vacuous: much of the array sees the subject.
          EXPECT_GT(c.hits, c.pixels / 4) << what;
          EXPECT_LE(static_cast<double>(c.mismatches),
                    kMaxMismatchFraction * static_cast<double>(c.pixels))
              << what;
          EXPECT_LE(static_cast<double>(c.loose),
                    kMaxLooseBarycentricFraction * static_cast<double>(c.hits))
              << what;
          EXPECT_LE(c.max_point, kPointToleranceMm) << what;
          if (packets_too && z_c == 43.0) {
            // The packet path finds the same hits as the per-lens one.
            const std::vector<PixelHit> lens_hits = own.hits();
            own.trace(PacketsOnly(tracer), mesh, pool);
            const Comparison p = compare(embree.hits(), own.hits(), mesh);
            EXPECT_LE(static_cast<double>(p.mismatches),
                      kMaxMismatchFraction * static_cast<double>(p.pixels))
                << what << " (packets)";
            EXPECT_LE(p.max_point, kPointToleranceMm) << what << " (packets)";
            size_t differ = 0;
            for (size_t i = 0; i < lens_hits.size(); ++i) {
              differ += lens_hits[i].prim != own.hits()[i].prim;
            }
            EXPECT_LE(static_cast<double>(differ),
                      kMaxMismatchFraction * static_cast<double>(p.pixels))
                << what << " (packets against the per-lens path)";
            own.trace(tracer, mesh, pool);
          }
          // The two builds of the loops agree bit for bit.
          if (first.empty()) {
            first = own.hits();
          } else {
            size_t differ = 0;
            for (size_t i = 0; i < first.size(); ++i) {
              differ += first[i].prim != own.hits()[i].prim || first[i].u != own.hits()[i].u ||
                        first[i].v != own.hits()[i].v;
            }
            EXPECT_EQ(differ, 0u) << what;
          }
        }
      }
    }
  }
}

// A wavy surface with a nearer block in front of it (silhouettes: skins for
// the polygon model, cuts for polygon-edge) and holes of missing depth.
RgbdFrame analyticFrame() {
  RgbdFrame frame = testing::heightFieldFrame(
      [](double x, double y) { return 1000.0 + 60.0 * std::sin(x / 80.0) * std::cos(y / 70.0); },
      [](double x, double y) {
        return cv::Vec3b(static_cast<uint8_t>(128 + 100 * std::sin(x / 9.0)),
                         static_cast<uint8_t>(128 + 100 * std::cos(y / 11.0)), 90);
      },
      testing::kinectLikeDepth());
  cv::Mat& depth = frame.depth_mm;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      float& z = depth.at<float>(v, u);
      if (u > 180 && u < 300 && v > 120 && v < 260) {
        z -= 250.0f;  // the block
      }
      const double du = u - 360.0, dv = v - 300.0;
      if (du * du + dv * dv < 30.0 * 30.0 || (u * 7 + v * 13) % 97 == 0) {
        z = 0.0f;  // holes
      }
    }
  }
  return frame;
}

TEST(PolygonEiaTracers, HeightFieldGivesEmbreesHitsOnAnAnalyticFrame) {
  MappingSpec mapping;  // auto anchor, fill scale
  expectSameHits(analyticFrame(), mapping, "analytic", /*packets_too=*/true);
}

TEST(PolygonEiaTracers, HeightFieldGivesEmbreesEiaOnAnAnalyticFrame) {
  ThreadPool pool(2);
  const RgbdFrame frame = analyticFrame();
  for (const Pickup pickup : {Pickup::Orthoscopic, Pickup::Direct}) {
    RenderSpec a, b;
    a.pickup = b.pickup = pickup;
    a.tracer = Tracer::Embree;
    b.tracer = Tracer::HeightField;
    FrameRenderer embree(DisplaySpec{}, MappingSpec{}, MeshSpec{}, a, pool);
    FrameRenderer height(DisplaySpec{}, MappingSpec{}, MeshSpec{}, b, pool);
    cv::Mat ea, eb;
    embree.render(frame, ModelMethod::PolygonEdge, 43.0, ea);
    height.render(frame, ModelMethod::PolygonEdge, 43.0, eb);
    // The height field needs no Embree device (nor its TBB worker thread);
    // the Embree renderer, the reference, has one.
    EXPECT_FALSE(height.hasEmbreeScene());
    EXPECT_TRUE(embree.hasEmbreeScene());
    ASSERT_EQ(ea.size(), eb.size());
    // Barycentrics equal to ~1e-4 can still round a colour channel the
    // other way: a pixel differs when a channel is more than 2 apart.
    size_t differ = 0, lit = 0;
    for (int y = 0; y < ea.rows; ++y) {
      for (int x = 0; x < ea.cols; ++x) {
        const cv::Vec3b a_px = ea.at<cv::Vec3b>(y, x), b_px = eb.at<cv::Vec3b>(y, x);
        int far = 0;
        for (int ch = 0; ch < 3; ++ch) {
          far = std::max(far, std::abs(int{a_px[ch]} - int{b_px[ch]}));
        }
        differ += far > 2;
        lit += b_px != cv::Vec3b(0, 0, 0);
      }
    }
    EXPECT_LE(static_cast<double>(differ), kMaxMismatchFraction * static_cast<double>(ea.total()));
    EXPECT_GT(lit, ea.total() / 4);
  }
}

// The pyramid made in bands over the pool is the one made on one thread,
// box for box, and so are the hits traced with it.
TEST(PolygonEiaTracers, PyramidMadeOnThePoolEqualsTheOneMadeOnOneThread) {
  ThreadPool pool(2);
  const RgbdFrame frame = analyticFrame();
  RenderSpec spec;
  spec.tracer = Tracer::HeightField;
  FrameRenderer renderer(DisplaySpec{}, MappingSpec{}, MeshSpec{}, spec, pool);
  cv::Mat eia;
  ASSERT_TRUE(renderer.render(frame, ModelMethod::PolygonEdge, 43.0, eia).had_depth);
  const GridMesh& mesh = renderer.mesh();
  HeightFieldTracer alone, banded;
  alone.setMesh(mesh);
  banded.setMesh(mesh, &pool);
  ASSERT_EQ(alone.levels(), banded.levels());
  ASSERT_GT(alone.levels(), 4);
  size_t boxes = 0, empty = 0;
  for (int l = 0; l < alone.levels(); ++l) {
    const auto& a = alone.level(l);
    const auto& b = banded.level(l);
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    ASSERT_EQ(a.boxes.size(), b.boxes.size());
    for (size_t i = 0; i < a.boxes.size(); ++i) {
      ++boxes;
      empty += std::isinf(a.boxes[i].lo[0]);  // an empty box is +inf on both sides
      EXPECT_EQ(std::memcmp(&a.boxes[i], &b.boxes[i], sizeof a.boxes[i]), 0)
          << "level " << l << " box " << i;
    }
  }
  // The frame's holes and cuts leave empty cells, and most are not.
  EXPECT_GT(empty, 0u);
  EXPECT_LT(empty, boxes / 4);
  PolygonEiaRenderer own(renderer.display(), spec);
  own.trace(alone, mesh, pool);
  const std::vector<PixelHit> first = own.hits();
  own.trace(banded, mesh, pool);
  size_t differ = 0;
  for (size_t i = 0; i < first.size(); ++i) {
    differ += first[i].prim != own.hits()[i].prim || first[i].u != own.hits()[i].u ||
              first[i].v != own.hits()[i].v;
  }
  EXPECT_EQ(differ, 0u);
}

// A flat sheet of fine cells a fraction of a millimetre from the lens plane,
// in front of it or behind it, around one lens centre c: every ray of that
// lens passes through c, so each one hits the sheet, at |z| tan of its slope
// beside c. Such cells are nearer the lens plane than the tracer projects
// through c (0.5 mm), and those beside c (not only the one above it) must
// still be tested: before, every ray missed that did not hit the cell
// straight above c.
TEST(PolygonEiaTracers, SheetAtTheLensPlaneIsHitByEveryRayOfItsLens) {
  const DisplayGeometry display{DisplaySpec{}};
  const LensIndex lens{display.lensesX() / 2, display.lensesY() / 2};
  const Vec3 c = display.lensCenter(lens);
  constexpr int kSide = 101;           // vertices per side
  constexpr double kSpacingMm = 0.01;  // finer than the rays spread at |z| = 0.3 mm
  for (const double z : {0.3, -0.3}) {
    GridMesh mesh;
    mesh.width = mesh.height = kSide;
    for (int y = 0; y < kSide; ++y) {
      for (int x = 0; x < kSide; ++x) {
        const Vec3 p{c.x + (x - kSide / 2) * kSpacingMm, c.y + (kSide / 2 - y) * kSpacingMm, z};
        mesh.positions.insert(
            mesh.positions.end(),
            {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)});
        mesh.vertex_valid.push_back(1);
        mesh.bounds.extend(p);
        if (x + 1 < kSide && y + 1 < kSide) {
          const uint32_t v1 = static_cast<uint32_t>(y * kSide + x), v2 = v1 + 1, v4 = v1 + kSide,
                         v3 = v4 + 1;
          mesh.triangles.insert(mesh.triangles.end(), {v1, v2, v4, v2, v3, v4});
        }
      }
    }
    mesh.positions.push_back(0.0f);  // the pad
    mesh.triangle_kept.assign(mesh.gridTriangleCount(), 1);
    mesh.kept_count = mesh.gridTriangleCount();
    LensRays rays;
    const size_t active = makeLensRays(display, lens, Pickup::Orthoscopic, mesh.bounds, rays);
    ASSERT_EQ(active, rays.valid.size()) << "z " << z;
    std::vector<LensHits> found;
    for (const TracerLoops l : {TracerLoops::Baseline, TracerLoops::Avx2}) {
      if (!tracerLoopsAvailable(l)) {
        continue;
      }
      HeightFieldTracer tracer(l);
      tracer.setMesh(mesh);
      found.emplace_back();
      tracer.intersectLens(rays, found.back());
    }
    const LensHits& h = found.front();
    size_t hit = 0;
    for (size_t i = 0; i < rays.valid.size(); ++i) {
      if (!(h.t[i] < std::numeric_limits<float>::infinity())) {
        continue;
      }
      ++hit;
      // On the sheet, beside c by |z| times the ray's lateral slope.
      const double px = rays.org_x[i] + h.t[i] * rays.dir_x[i];
      const double py = rays.org_y[i] + h.t[i] * rays.dir_y[i];
      const double pz = rays.org_z[i] + h.t[i] * rays.dir_z[i];
      EXPECT_NEAR(pz, z, 1e-4);
      EXPECT_NEAR(px, c.x + z * rays.dir_x[i] / rays.dir_z[i], 1e-4);
      EXPECT_NEAR(py, c.y + z * rays.dir_y[i] / rays.dir_z[i], 1e-4);
    }
    EXPECT_EQ(hit, active) << "z " << z;
    for (const LensHits& other : found) {
      EXPECT_EQ(std::memcmp(other.prim.data(), h.prim.data(), h.prim.size() * sizeof h.prim[0]), 0);
      EXPECT_EQ(std::memcmp(other.t.data(), h.t.data(), h.t.size() * sizeof h.t[0]), 0);
    }
  }
}

class RealFramesTracers : public ::testing::TestWithParam<SampleFrame> {};

TEST_P(RealFramesTracers, HeightFieldGivesEmbreesHits) {
  const SampleFrame& f = GetParam();
  auto frame = loadSampleFrame(f);
  ASSERT_TRUE(frame.ok()) << (frame.ok() ? "" : frame.error().message);
  MappingSpec mapping;
  mapping.near_mm = 400;
  mapping.far_mm = 10000;
  expectSameHits(*frame, mapping, f.name);
}

INSTANTIATE_TEST_SUITE_P(TestData, RealFramesTracers, sampleFrameParams(), sampleFrameTestName);

}  // namespace
}  // namespace lenslet

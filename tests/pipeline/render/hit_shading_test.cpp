// Shading from per-vertex colour coordinates: the interpolated coordinate of
// every hit against the exact per-hit projection (a derived bound), and the
// EIA against the per-hit shading it replaced, on analytic and real frames.

#include "pipeline/render/hit_shading.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "pipeline/camera/sample_frames.h"
#include "pipeline/render/color_sampler.h"
#include "pipeline/render/frame_renderer.h"
#include "pipeline/render/vertex_color_coords.h"

namespace lenslet {
namespace {

ThreadPool& pool() {
  static ThreadPool p(2);
  return p;
}

// A Kinect v2-like pair with everything the exact projection has: depth and
// colour distortion, a rotated and shifted colour camera (52 mm baseline).
CameraModel distortedPair() {
  CameraModel m;
  m.depth = Intrinsics{512, 424, 365.0, 365.0, 257.0, 205.0, {0.09, -0.27, 0.0, 0.0, 0.09}};
  m.color = Intrinsics{1920, 1080, 1081.4, 1081.4, 959.5, 539.5, {0.03, -0.05, 0.001, -0.001, 0}};
  const double a = 0.02;  // rad about the y axis
  m.rotation = Mat3{{std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)}};
  m.translation_mm = {52.0, -1.5, 2.0};
  return m;
}

// A plane through (0, 0, 1000 mm) tilted 35 degrees about the y axis: every
// grid cell is a stretched, slanted triangle pair, as on a real subject.
RgbdFrame tiltedPlane(const CameraModel& camera, const cv::Mat& color) {
  const double tilt = 35.0 * M_PI / 180.0;
  const Vec3 n{std::sin(tilt), 0.0, std::cos(tilt)};
  const double d = 1000.0 * n.z;
  const DepthRayTable rays(camera.depth);
  RgbdFrame frame;
  frame.camera = camera;
  frame.depth_mm = cv::Mat(camera.depth.height, camera.depth.width, CV_32FC1);
  for (int v = 0; v < camera.depth.height; ++v) {
    for (int u = 0; u < camera.depth.width; ++u) {
      const Vec3& r = rays.ray(u, v);
      const float z = static_cast<float>(d / (n.x * r.x + n.y * r.y + n.z * r.z));
      frame.depth_mm.at<float>(v, u) = (z > 500.0f && z < 2000.0f) ? z : 0.0f;
    }
  }
  frame.color = color;
  return frame;
}

MappingSpec fixedMapping() {
  MappingSpec m;
  m.anchor = AnchorMode::Fixed;
  m.fixed_anchor_mm = {0, 0, 1000};
  m.scale = ScaleMode::Fixed;
  m.fixed_scale = 0.15;
  return m;
}

// The Hessian (3 x 3, camera mm) of one colour pixel coordinate at p, by
// central differences; its Frobenius norm bounds the spectral one.
double hessianNorm(const CameraModel& camera, const Vec3& p, int coordinate) {
  const double e = 0.05;  // mm: the Hessian is smooth at mm scale, rounding stays below 1e-9
  auto f = [&](const Vec3& q) {
    const PixelCoord c = *camera.colorPixelOf(q);
    return coordinate == 0 ? c.u : c.v;
  };
  const Vec3 axes[3] = {{e, 0, 0}, {0, e, 0}, {0, 0, e}};
  double sum = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double h = (f(p + axes[i] + axes[j]) - f(p + axes[i] - axes[j]) -
                        f(p - axes[i] + axes[j]) + f(p - axes[i] - axes[j])) /
                       (4 * e * e);
      sum += h * h;
    }
  }
  return std::sqrt(sum);
}

// The bound. For a hit p = sum l_i p_i on a triangle p_0 p_1 p_2 and a smooth
// projection f, Taylor about p gives f(p_i) = f(p) + J (p_i - p) + 1/2
// (p_i - p)' H(xi_i) (p_i - p); weighted by l_i the linear terms cancel, so
// |sum l_i f(p_i) - f(p)| <= 1/2 max|H| max|p_i - p|^2 <= 1/2 max|H| h^2,
// h the longest edge. Per unit of depth the perspective part of |H| is about
// f_c / Z^2 (1 + 2 |X| / Z), distortion adds a little; at Z = 1 m, f_c = 1081
// px and a grid cell's longest edge of 3.4 to 5 mm (1 m / 365 px on a 35
// degree slope, diagonal) that is 0.006 to 0.03 colour px. |H| is taken at
// the triangle's vertices and enlarged by 10 % for its variation inside (the
// point is within 5 mm of a vertex, 0.5 % of its depth).
double interpolationBound(const CameraModel& camera, const Vec3 p[3], int coordinate) {
  double h2 = 0, hessian = 0;
  for (int i = 0; i < 3; ++i) {
    const Vec3 e = p[(i + 1) % 3] - p[i];
    h2 = std::max(h2, e.x * e.x + e.y * e.y + e.z * e.z);
    hessian = std::max(hessian, hessianNorm(camera, p[i], coordinate));
  }
  return 0.5 * 1.1 * hessian * h2;
}

TEST(HitShading, InterpolatedColourCoordinatesAreWithinTheDerivedBoundOfTheExactProjection) {
  const CameraModel camera = distortedPair();
  const RgbdFrame frame = tiltedPlane(camera, cv::Mat(1080, 1920, CV_8UC3, cv::Scalar::all(128)));
  FrameRenderer renderer(DisplaySpec{}, fixedMapping(), MeshSpec{}, RenderSpec{}, pool());
  cv::Mat eia;
  const FrameResult result = renderer.render(frame, ModelMethod::Polygon, 43.0, eia);
  const GridMesh& mesh = renderer.mesh();
  std::vector<float> uv;
  computeVertexColorCoords(mesh, result.mapping, PinholeColorProjection(camera), cv::Mat(), pool(),
                           uv);

  // Float storage of the coordinates (about 1e-4 px at 1920) and of the
  // barycentrics (the same for both sides) add at most this much.
  constexpr double kFloatSlackPx = 2e-3;
  size_t checked = 0;
  double worst_error = 0, worst_bound = 0;
  for (const PixelHit& hit : renderer.hits()) {
    if (hit.prim == PixelHit::kNoHit) {
      continue;
    }
    const uint32_t* tri = &mesh.triangles[3 * static_cast<size_t>(hit.prim)];
    const double w[3] = {1.0 - hit.u - hit.v, hit.u, hit.v};
    Vec3 p[3], at{};
    for (int i = 0; i < 3; ++i) {
      p[i] = result.mapping.toCamera(mesh.vertex(tri[i]));
      at = at + p[i] * w[i];
    }
    const PixelCoord exact = *camera.colorPixelOf(at);
    for (int c = 0; c < 2; ++c) {
      double interpolated = 0;
      for (int i = 0; i < 3; ++i) {
        interpolated += w[i] * uv[2 * tri[i] + c];
      }
      const double error = std::abs(interpolated - (c == 0 ? exact.u : exact.v));
      // Checking every hit's bound is slow (18 projections each): every 7th.
      if (checked % 7 == 0) {
        const double bound = interpolationBound(camera, p, c);
        worst_bound = std::max(worst_bound, bound);
        EXPECT_LE(error, bound + kFloatSlackPx) << "hit on triangle " << hit.prim;
      }
      worst_error = std::max(worst_error, error);
    }
    ++checked;
  }
  ASSERT_GT(checked, 100000u);
  EXPECT_LT(worst_bound, 0.05);
  EXPECT_LT(worst_error, 0.05);
  std::printf("interpolated colour coordinates: worst error %.4f px, worst bound %.4f px\n",
              worst_error, worst_bound);
}

// The per-hit shading this replaced: each hit projected exactly, sampled
// bilinearly (color_sampler.h).
// `skins` marks the pixels whose triangle spans more than 5 % in depth: the
// polygon method's rubber sheets across depth jumps, where the colour is
// meaningless either way and the projection far from linear over the
// triangle.
cv::Mat exactShading(const FrameRenderer& renderer, const RgbdFrame& frame,
                     const DisplayMapping& mapping, cv::Mat& skins) {
  const ColorSampler sampler(frame.camera, frame.color, mapping);
  const DisplayGeometry& d = renderer.display();
  cv::Mat eia(d.eiaHeight(), d.eiaWidth(), CV_8UC3, cv::Scalar::all(0));
  skins = cv::Mat(d.eiaHeight(), d.eiaWidth(), CV_8UC1, cv::Scalar::all(0));
  const GridMesh& mesh = renderer.mesh();
  for (int y = 0; y < d.eiaHeight(); ++y) {
    for (int x = 0; x < d.eiaWidth(); ++x) {
      const PixelHit& h = renderer.hits()[static_cast<size_t>(y) * d.eiaWidth() + x];
      if (h.prim == PixelHit::kNoHit) {
        continue;
      }
      const uint32_t* tri = &mesh.triangles[3 * static_cast<size_t>(h.prim)];
      const Vec3 p = mesh.vertex(tri[0]) * (1.0 - h.u - h.v) + mesh.vertex(tri[1]) * h.u +
                     mesh.vertex(tri[2]) * h.v;
      double z_lo = 1e300, z_hi = 0;
      for (int i = 0; i < 3; ++i) {
        const double z = mapping.toCamera(mesh.vertex(tri[i])).z;
        z_lo = std::min(z_lo, z);
        z_hi = std::max(z_hi, z);
      }
      skins.at<uint8_t>(y, x) = z_hi > 1.05 * z_lo ? 1 : 0;
      if (auto bgr = sampler.atDisplayPoint(p); bgr) {
        eia.at<cv::Vec3b>(y, x) = cv::Vec3b((*bgr)[0], (*bgr)[1], (*bgr)[2]);
      }
    }
  }
  return eia;
}

struct Difference {
  double mean = 0;    // mean absolute difference per channel, levels
  double over_2 = 0;  // fraction of lit pixels with a channel more than 2 levels off
  size_t lit = 0;
};

// Over the lit pixels outside `skip` (may be empty).
Difference compare(const cv::Mat& a, const cv::Mat& b, const cv::Mat& skip = cv::Mat()) {
  Difference out;
  double sum = 0;
  size_t over = 0;
  for (int y = 0; y < a.rows; ++y) {
    for (int x = 0; x < a.cols; ++x) {
      const cv::Vec3b p = a.at<cv::Vec3b>(y, x), q = b.at<cv::Vec3b>(y, x);
      if ((p == cv::Vec3b() && q == cv::Vec3b()) || (!skip.empty() && skip.at<uint8_t>(y, x))) {
        continue;
      }
      ++out.lit;
      int worst = 0;
      for (int c = 0; c < 3; ++c) {
        const int diff = std::abs(int{p[c]} - int{q[c]});
        sum += diff;
        worst = std::max(worst, diff);
      }
      over += worst > 2 ? 1 : 0;
    }
  }
  out.mean = out.lit ? sum / (3.0 * static_cast<double>(out.lit)) : 0;
  out.over_2 = out.lit ? static_cast<double>(over) / static_cast<double>(out.lit) : 0;
  return out;
}

TEST(HitShading, EiaOfATexturedTiltedPlaneMatchesPerHitShading) {
  const CameraModel camera = distortedPair();
  cv::Mat color(1080, 1920, CV_8UC3);
  for (int y = 0; y < color.rows; ++y) {
    for (int x = 0; x < color.cols; ++x) {
      color.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(128 + 100 * std::sin(x / 3.0)),
                                            static_cast<uint8_t>(128 + 100 * std::cos(y / 4.0)),
                                            static_cast<uint8_t>((x ^ y) & 0xFF));
    }
  }
  const RgbdFrame frame = tiltedPlane(camera, color);
  FrameRenderer renderer(DisplaySpec{}, fixedMapping(), MeshSpec{}, RenderSpec{}, pool());
  cv::Mat eia;
  const FrameResult result = renderer.render(frame, ModelMethod::Polygon, 43.0, eia);
  cv::Mat skins;
  const Difference d = compare(eia, exactShading(renderer, frame, result.mapping, skins));
  ASSERT_GT(d.lit, 100000u);
  // 0.03 px of coordinate error moves a sample by at most 0.03 of a
  // neighbour difference; the XOR channel jumps by up to 255 between pixels.
  EXPECT_LT(d.mean, 0.5);
  EXPECT_LT(d.over_2, 0.02);
}

TEST(HitShading, EiasOfTheRealFramesMatchPerHitShading) {
  for (const SampleFrame& f : sampleFrames()) {
    Result<RgbdFrame> frame = loadSampleFrame(f);
    ASSERT_TRUE(frame) << frame.error().message;
    for (ModelMethod method : {ModelMethod::Polygon, ModelMethod::PolygonOutline}) {
      MappingSpec mapping;  // the kiosk's fill mapping
      FrameRenderer renderer(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool());
      cv::Mat eia;
      const FrameResult result = renderer.render(*frame, method, 43.0, eia);
      cv::Mat skins;
      const cv::Mat exact = exactShading(renderer, *frame, result.mapping, skins);
      const Difference d = compare(eia, exact, skins);
      const Difference all = compare(eia, exact);
      ASSERT_GT(d.lit, 10000u) << f.name;
      EXPECT_LT(d.mean, 0.1) << f.name;
      EXPECT_LT(d.over_2, 0.002) << f.name;
      // Skins only where the polygon method makes them.
      EXPECT_LT(all.over_2, method == ModelMethod::Polygon ? 0.05 : 0.002) << f.name;
      std::printf(
          "%s method %d: mean difference %.3f levels, %.4f of lit pixels over 2 "
          "(%.4f with skins)\n",
          f.name, static_cast<int>(method), d.mean, d.over_2, all.over_2);
    }
  }
}

TEST(HitShading, AVertexWithoutColourLeavesItsTrianglesHitsBackground) {
  GridMesh mesh;
  mesh.width = 2;
  mesh.height = 2;
  mesh.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0};
  mesh.triangles = {0, 1, 2, 1, 3, 2};
  const DisplayGeometry display{DisplaySpec{}};
  std::vector<PixelHit> hits(static_cast<size_t>(display.eiaWidth()) * display.eiaHeight());
  const PixelSpan cols = display.columnSpan(0), rows = display.rowSpan(0);
  const size_t first = static_cast<size_t>(rows.begin) * display.eiaWidth() + cols.begin;
  hits[first] = PixelHit{0, 0.25f, 0.25f};
  hits[first + 1] = PixelHit{1, 0.25f, 0.25f};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Vertex 0 has no colour; the others sit on pixels (1, 0), (2, 0), (3, 0).
  const std::vector<float> uv = {nan, nan, 1, 0, 2, 0, 3, 0};
  cv::Mat image(1, 4, CV_8UC3);
  for (int x = 0; x < 4; ++x) {
    image.at<cv::Vec3b>(0, x) = cv::Vec3b(static_cast<uint8_t>(40 * x), 7, 9);
  }
  cv::Mat eia(display.eiaHeight(), display.eiaWidth(), CV_8UC3, cv::Scalar::all(0));
  const cv::Vec3b background(1, 2, 3);
  shadeLensHits(display, LensIndex{0, 0}, hits, mesh, HitColorSource{image, uv}, background, eia);
  EXPECT_EQ(eia.at<cv::Vec3b>(rows.begin, cols.begin), background);
  // Triangle 1 (vertices 1, 3, 2): u = 0.5 * 1 + 0.25 * 3 + 0.25 * 2 = 1.75,
  // between pixels 1 and 2: 40 + 0.75 * 40 = 70.
  EXPECT_EQ(eia.at<cv::Vec3b>(rows.begin, cols.begin + 1), cv::Vec3b(70, 7, 9));
  EXPECT_EQ(eia.at<cv::Vec3b>(rows.begin, cols.begin + 2), background);  // no hit
}

}  // namespace
}  // namespace lenslet

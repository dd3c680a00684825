// The polygon EIA and its CIIR on analytic scenes: focus, orientation,
// occlusion and the absence of holes.

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/eval/ciir.h"
#include "pipeline/eval/image_metrics.h"
#include "pipeline/render/frame_renderer.h"
#include "tests/support/synthetic_frames.h"

namespace lenslet {
namespace {

using testing::kinectLikeDepth;

MappingSpec fixedMapping(double scale) {
  MappingSpec m;
  m.anchor = AnchorMode::Fixed;
  m.fixed_anchor_mm = {0, 0, 1000};
  m.scale = ScaleMode::Fixed;
  m.fixed_scale = scale;
  m.depth_gain = 1.0;
  return m;
}

// A smooth colour texture on the plane (camera mm), periods of 40-70 mm,
// i.e. 6-10 mm on the display at s = 0.15.
cv::Vec3b smoothTexture(double x, double y) {
  auto level = [](double v) { return static_cast<uint8_t>(std::lround(128 + 90 * v)); };
  return {level(std::sin(x / 9.0)), level(std::cos(y / 11.0)), level(std::sin((x + y) / 7.0))};
}

// The image a perfect reconstruction at the plane shows: output pixel centre
// (x, y) on the display maps back to camera (x / s, -y / s) on the plane.
cv::Mat analyticCiir(const DisplayGeometry& d, double scale,
                     const std::function<cv::Vec3b(double, double)>& texture) {
  const cv::Size size = ciirSize(d);
  cv::Mat out(size, CV_8UC3);
  const double w = d.lensesX() * d.lensPitch(), h = d.lensesY() * d.lensPitch();
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      const double x = ((c + 0.5) / size.width - 0.5) * w;
      const double y = (0.5 - (r + 0.5) / size.height) * h;
      out.at<cv::Vec3b>(r, c) = texture(x / scale, -y / scale);
    }
  }
  return out;
}

struct Rendered {
  cv::Mat eia;
  FrameResult result;
};

Rendered renderFrame(const RgbdFrame& frame, const MappingSpec& mapping, ModelMethod method,
                     double z_c, Pickup pickup = Pickup::Orthoscopic,
                     DisplaySpec display = DisplaySpec{}) {
  static ThreadPool pool(2);
  RenderSpec render;
  render.pickup = pickup;
  FrameRenderer renderer(display, mapping, MeshSpec{}, render, pool);
  Rendered out;
  out.result = renderer.render(frame, method, z_c, out.eia);
  return out;
}

TEST(PolygonEia, PlaneReconstructsSharplyAtItsDepthOnly) {
  const double s = 0.15;
  const RgbdFrame frame =
      testing::planeFrame(1000.0, smoothTexture, kinectLikeDepth(), kinectLikeDepth());
  const Rendered r = renderFrame(frame, fixedMapping(s), ModelMethod::Polygon, 43.0);
  const DisplayGeometry d{DisplaySpec{}};
  const cv::Mat truth = analyticCiir(d, s, smoothTexture);

  const double at_plane = psnrDb(reconstructCiir(r.eia, d, 43.0), truth);
  const double nearer = psnrDb(reconstructCiir(r.eia, d, 53.0), truth);
  const double farther = psnrDb(reconstructCiir(r.eia, d, 33.0), truth);
  std::printf("plane at 43 mm: CIIR PSNR at 33 / 43 / 53 mm = %.2f / %.2f / %.2f dB\n", farther,
              at_plane, nearer);
  EXPECT_GE(at_plane, 30.0);
  EXPECT_LT(nearer, at_plane - 3.0);
  EXPECT_LT(farther, at_plane - 3.0);
}

TEST(PolygonEia, ExactPitchRatioAlsoFocusesAtThePlane) {
  const double s = 0.15;
  DisplaySpec exact;
  exact.pixels_per_lens = 0;
  const RgbdFrame frame =
      testing::planeFrame(1000.0, smoothTexture, kinectLikeDepth(), kinectLikeDepth());
  const Rendered r =
      renderFrame(frame, fixedMapping(s), ModelMethod::Polygon, 43.0, Pickup::Orthoscopic, exact);
  const DisplayGeometry d{exact};
  const cv::Mat truth = analyticCiir(d, s, smoothTexture);
  EXPECT_GE(psnrDb(reconstructCiir(r.eia, d, 43.0), truth), 30.0);
}

// A letter F in the camera's view: vertical bar on the left, top bar, middle bar.
cv::Vec3b letterF(double x, double y) {
  const bool stem = x > -150 && x < -90 && y > -200 && y < 200;
  const bool top = x > -150 && x < 150 && y > -200 && y < -140;
  const bool middle = x > -150 && x < 60 && y > -30 && y < 30;
  const uint8_t v = (stem || top || middle) ? 255 : 0;
  return {v, v, v};
}

double correlation(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat fa, fb;
  cv::cvtColor(a, fa, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b, fb, cv::COLOR_BGR2GRAY);
  fa.convertTo(fa, CV_64F);
  fb.convertTo(fb, CV_64F);
  fa -= cv::mean(fa)[0];
  fb -= cv::mean(fb)[0];
  return fa.dot(fb) / std::sqrt(fa.dot(fa) * fb.dot(fb));
}

TEST(PolygonEia, LetterReadsUnmirroredAsTheViewerSeesIt) {
  const double s = 0.15;
  const RgbdFrame frame =
      testing::planeFrame(1000.0, letterF, kinectLikeDepth(), kinectLikeDepth());
  const Rendered r = renderFrame(frame, fixedMapping(s), ModelMethod::Polygon, 43.0);
  const DisplayGeometry d{DisplaySpec{}};
  const cv::Mat ciir = reconstructCiir(r.eia, d, 43.0);
  // The viewer sees what the camera sees: the camera image's top-left is the
  // reconstruction's top-left (a photograph, not a mirror).
  const cv::Mat expected = analyticCiir(d, s, letterF);
  cv::Mat mirrored, flipped;
  cv::flip(expected, mirrored, 1);
  cv::flip(expected, flipped, 0);
  const double c_ok = correlation(ciir, expected);
  EXPECT_GT(c_ok, 0.9);
  EXPECT_GT(c_ok, correlation(ciir, mirrored) + 0.3);
  EXPECT_GT(c_ok, correlation(ciir, flipped) + 0.3);
  // The stem is on the left: the left third is brighter than the right third.
  cv::Mat gray;
  cv::cvtColor(ciir, gray, cv::COLOR_BGR2GRAY);
  const int w = gray.cols;
  const double left = cv::mean(gray(cv::Rect(0, 0, w / 3, gray.rows)))[0];
  const double right = cv::mean(gray(cv::Rect(2 * w / 3, 0, w / 3, gray.rows)))[0];
  EXPECT_GT(left, right);
}

TEST(PolygonEia, OrthoscopicShowsTheNearSquareDirectPickupTheFarPlane) {
  // Far plane at 1000 mm (red), near square at 700 mm (green), |X|,|Y| < 50.
  const Intrinsics cam = kinectLikeDepth();
  RgbdFrame frame = testing::planeFrame(
      1000.0, [](double, double) { return cv::Vec3b(0, 0, 255); }, cam, cam);
  const double half = 50.0, z_near = 700.0;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Vec3 ray = cam.unprojectRay({double(u), double(v)});
      if (std::abs(ray.x * z_near) < half && std::abs(ray.y * z_near) < half) {
        frame.depth_mm.at<float>(v, u) = static_cast<float>(z_near);
        frame.color.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 255, 0);
      }
    }
  }
  const double s = 0.15;
  MappingSpec mapping = fixedMapping(s);  // s_z = 0.15: square at z = 43 + 45 = 88
  mapping.max_depth_extent_mm = 100.0;
  const DisplayGeometry d{DisplaySpec{}};
  const Rendered ortho =
      renderFrame(frame, mapping, ModelMethod::PolygonEdge, 43.0, Pickup::Orthoscopic);
  const Rendered direct =
      renderFrame(frame, mapping, ModelMethod::PolygonEdge, 43.0, Pickup::Direct);

  // Along each pixel's line c + t d: where does it cross z = 43 (far plane)
  // and z = 88 (square, display half-size 7.5 mm)? The camera cannot see the
  // far plane behind the square: plane points with max(|X|, |Y|) < 50 / 0.7
  // mm are missing from the capture. Count lines that cross the square and
  // the captured plane, each 0.5 mm clear of an edge.
  const double z_far = 43.0, z_sq = 43.0 + s * (1000.0 - z_near), half_d = s * half - 0.5;
  const double hidden_d = s * half * 1000.0 / z_near + 0.5;
  int both = 0, ortho_green = 0, direct_red = 0;
  for (int y = 0; y < d.eiaHeight(); ++y) {
    for (int x = 0; x < d.eiaWidth(); ++x) {
      const LensIndex lens = *d.lensOfPixel({x, y});
      const Vec3 c = d.lensCenter(lens);
      const Vec3 dir = *d.rayDirection({x, y});
      const Vec3 at_sq = c + dir * (z_sq / dir.z);
      const Vec3 at_far = c + dir * (z_far / dir.z);
      const double far_extent = std::max(std::abs(at_far.x), std::abs(at_far.y));
      if (std::abs(at_sq.x) > half_d || std::abs(at_sq.y) > half_d || far_extent < hidden_d ||
          far_extent > 70) {
        continue;
      }
      ++both;
      ortho_green += ortho.eia.at<cv::Vec3b>(y, x) == cv::Vec3b(0, 255, 0);
      direct_red += direct.eia.at<cv::Vec3b>(y, x) == cv::Vec3b(0, 0, 255);
    }
  }
  std::printf("rays crossing both: %d; orthoscopic near colour %d, direct far colour %d\n", both,
              ortho_green, direct_red);
  ASSERT_GT(both, 500);  // about one pixel per lens: the geometry allows few
  EXPECT_GE(ortho_green, both * 0.99);
  EXPECT_GE(direct_red, both * 0.99);
}

double emptyFraction(const cv::Mat& eia) {
  size_t empty = 0;
  for (int y = 0; y < eia.rows; ++y) {
    for (int x = 0; x < eia.cols; ++x) {
      empty += eia.at<cv::Vec3b>(y, x) == cv::Vec3b(0, 0, 0);
    }
  }
  return static_cast<double>(empty) / static_cast<double>(eia.total());
}

TEST(PolygonEia, NoHolesAtThePapersScaleWherePointsLeaveMany) {
  // A smooth curved surface filling the 512 x 424 view, never black.
  const auto height = [](double x, double y) {
    return 1000.0 + 40.0 * std::sin(x / 80.0) * std::cos(y / 60.0);
  };
  const auto texture = [](double x, double y) {
    return cv::Vec3b(static_cast<uint8_t>(100 + 50 * std::sin(x / 30)), 150,
                     static_cast<uint8_t>(100 + 50 * std::cos(y / 30)));
  };
  const RgbdFrame frame = testing::heightFieldFrame(height, texture, kinectLikeDepth());
  MappingSpec mapping;
  mapping.anchor = AnchorMode::Fixed;
  mapping.fixed_anchor_mm = {0, 0, 1000};
  mapping.scale = ScaleMode::Paper;  // s = OP fx / Z0 = 0.589 * 365 / 1000 = 0.215
  const Rendered polygon = renderFrame(frame, mapping, ModelMethod::Polygon, 43.0);
  const Rendered points = renderFrame(frame, mapping, ModelMethod::Points, 43.0);
  // The surface spans 512 * 0.589 = 302 mm of display > the 150 mm array, so
  // the whole EIA is its footprint.
  const double polygon_empty = emptyFraction(polygon.eia);
  const double points_empty = emptyFraction(points.eia);
  std::printf("empty EIA pixels inside the footprint: polygon %.5f, point cloud %.5f\n",
              polygon_empty, points_empty);
  EXPECT_EQ(polygon_empty, 0.0);
  EXPECT_GT(points_empty, 0.05);  // tens of thousands of pixels
}

}  // namespace
}  // namespace lenslet

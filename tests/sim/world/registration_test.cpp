// Depth-to-colour registration of the simulated Kinect v2: a marker seen in
// the depth image appears in the colour image where the real unit's
// calibration (CameraModel::colorPixelOf) says it should, and the colour
// image carries the sensor noise it is asked for.

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet::sim {
namespace {

// Four red plates, 60 mm square, 150 mm in front of a white wall at 1 m,
// towards the corners of the view, where a wrong distortion or extrinsic
// would show most.
constexpr std::string_view kMarkers = R"(
[[object]]
name = "wall"
type = "plane"
width_mm = 3000
height_mm = 2400
pose = { position_mm = [0, 0, 1000] }
texture = { type = "solid", color = "#ffffff" }
[[object]]
name = "m0"
type = "plane"
width_mm = 60
height_mm = 60
pose = { position_mm = [-300, -200, 850] }
texture = { type = "solid", color = "#dc1e1e" }
[[object]]
name = "m1"
type = "plane"
width_mm = 60
height_mm = 60
pose = { position_mm = [320, -210, 850] }
texture = { type = "solid", color = "#dc1e1e" }
[[object]]
name = "m2"
type = "plane"
width_mm = 60
height_mm = 60
pose = { position_mm = [-310, 230, 850] }
texture = { type = "solid", color = "#dc1e1e" }
[[object]]
name = "m3"
type = "plane"
width_mm = 60
height_mm = 60
pose = { position_mm = [280, 200, 850] }
texture = { type = "solid", color = "#dc1e1e" }
)";

struct Blob {
  double u = 0, v = 0, z = 0;
  int pixels = 0;
};

TEST(SimWorldRegistration, MarkersAppearWhereTheCalibrationPutsThem) {
  Result<SceneDescription> scene = parseScene(kMarkers, "markers.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  Result<Kinect2SimSpec> spec = defaultKinect2SimSpec();
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  spec->noise = false;
  SimulatedKinect2 kinect(*scene, *spec, 2);
  const RgbdFrame frame = kinect.capture(0.0, 1);
  const CameraModel& cam = frame.camera;
  // The frame carries the real unit's calibration.
  EXPECT_NEAR(cam.translation_mm.x, -52.052476112081990, 1e-9);
  EXPECT_NEAR(cam.color.fx, 1059.9465578241038, 1e-9);

  const std::vector<Vec3> centres = {
      {-300, -200, 850}, {320, -210, 850}, {-310, 230, 850}, {280, 200, 850}};
  for (const Vec3& centre : centres) {
    // The marker in the depth image: pixels nearer than the wall near where it projects.
    const auto guess = cam.depth.project(centre);
    ASSERT_TRUE(guess.has_value());
    Blob depth_blob;
    for (int v = static_cast<int>(guess->v) - 30; v <= static_cast<int>(guess->v) + 30; ++v) {
      for (int u = static_cast<int>(guess->u) - 30; u <= static_cast<int>(guess->u) + 30; ++u) {
        const float z = frame.depth_mm.at<float>(v, u);
        if (z > 0 && z < 925) {
          depth_blob.u += u;
          depth_blob.v += v;
          depth_blob.z += z;
          ++depth_blob.pixels;
        }
      }
    }
    ASSERT_GT(depth_blob.pixels, 200);
    const double du = depth_blob.u / depth_blob.pixels, dv = depth_blob.v / depth_blob.pixels;
    const double dz = depth_blob.z / depth_blob.pixels;
    // Its 3D point from the depth pixel, and where the calibration puts it in colour.
    const Vec3 point = cam.depth.unprojectRay({du, dv}) * dz;
    const auto predicted = cam.colorPixelOf(point);
    ASSERT_TRUE(predicted.has_value());

    // The red marker in the colour image.
    Blob color_blob;
    for (int v = static_cast<int>(predicted->v) - 80; v <= static_cast<int>(predicted->v) + 80;
         ++v) {
      for (int u = static_cast<int>(predicted->u) - 80; u <= static_cast<int>(predicted->u) + 80;
           ++u) {
        const cv::Vec3b c = frame.color.at<cv::Vec3b>(v, u);
        if (c[2] > 150 && c[1] < 100) {
          color_blob.u += u;
          color_blob.v += v;
          ++color_blob.pixels;
        }
      }
    }
    ASSERT_GT(color_blob.pixels, 1000);
    const double cu = color_blob.u / color_blob.pixels, cv = color_blob.v / color_blob.pixels;
    EXPECT_LT(std::hypot(cu - predicted->u, cv - predicted->v), 1.5)
        << "marker at (" << centre.x << ", " << centre.y << "): colour centroid (" << cu << ", "
        << cv << "), calibration (" << predicted->u << ", " << predicted->v << ")";
  }
}

TEST(SimWorldRegistration, ColourHasSeededSensorNoiseOnlyWhenAsked) {
  Result<SceneDescription> scene = parseScene(kMarkers, "markers.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  Result<Kinect2SimSpec> spec = defaultKinect2SimSpec();
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  spec->color_noise_dn = 3.0;
  SimulatedKinect2 kinect(*scene, *spec, 2);
  const cv::Mat color = kinect.capture(0.0, 1).color;
  // A patch of the white wall: 255 minus half-normal noise of sigma 3 (clipped at 255).
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int v = 500; v < 580; ++v) {
    for (int u = 900; u < 1000; ++u) {
      const double g = color.at<cv::Vec3b>(v, u)[1];
      sum += g;
      sum2 += g * g;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // Clipped Gaussian: mean 255 - 3 sqrt(2/pi) / 2 ~ 253.8, deviation ~ 1.8.
  EXPECT_NEAR(mean, 255 - 3 * std::sqrt(2 / 3.14159265) / 2, 0.2);
  EXPECT_GT(sd, 1.2);
  EXPECT_LT(sd, 2.4);
}

}  // namespace
}  // namespace lenslet::sim

#include "pipeline/camera/camera_model.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "pipeline/camera/camera_file.h"

namespace lenslet {
namespace {

const std::filesystem::path kCameras = std::filesystem::path(LENSLET_SOURCE_DIR) / "config/cameras";

Intrinsics simpleCamera() {
  Intrinsics in;
  in.width = 640;
  in.height = 480;
  in.fx = 500;
  in.fy = 400;
  in.cx = 320;
  in.cy = 240;
  return in;
}

TEST(CameraModel, ProjectsWithoutDistortion) {
  const Intrinsics in = simpleCamera();
  EXPECT_FALSE(in.hasDistortion());
  // x = 0.1, y = -0.05: u = 500 * 0.1 + 320, v = 400 * -0.05 + 240.
  const auto p = in.project({100, -50, 1000});
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ(p->u, 370.0);
  EXPECT_DOUBLE_EQ(p->v, 220.0);
}

TEST(CameraModel, ProjectsWithRadialDistortion) {
  Intrinsics in = simpleCamera();
  in.distortion = {0.1, 0, 0, 0, 0};
  EXPECT_TRUE(in.hasDistortion());
  // r^2 = 0.01 + 0.0025 = 0.0125, factor 1 + 0.1 * 0.0125 = 1.00125:
  // x' = 0.100125, y' = -0.0500625.
  const auto p = in.project({100, -50, 1000});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->u, 500 * 0.100125 + 320, 1e-12);    // 370.0625
  EXPECT_NEAR(p->v, 400 * -0.0500625 + 240, 1e-12);  // 219.975
}

TEST(CameraModel, ProjectsWithTangentialDistortionAsOpenCv) {
  Intrinsics in = simpleCamera();
  in.distortion = {0, 0, 0.01, 0.02, 0};
  // x' = x + 2 p1 x y + p2 (r^2 + 2 x^2) = 0.1 - 0.0001 + 0.02 * 0.0325 = 0.10055
  // y' = y + p1 (r^2 + 2 y^2) + 2 p2 x y = -0.05 + 0.01 * 0.0175 - 0.0002 = -0.050025
  double xd = 0, yd = 0;
  in.distortNormalized(0.1, -0.05, xd, yd);
  EXPECT_NEAR(xd, 0.10055, 1e-15);
  EXPECT_NEAR(yd, -0.050025, 1e-15);
  const auto p = in.project({100, -50, 1000});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->u, 500 * 0.10055 + 320, 1e-12);
  EXPECT_NEAR(p->v, 400 * -0.050025 + 240, 1e-12);
}

TEST(CameraModel, ProjectsK2AndK3) {
  Intrinsics in = simpleCamera();
  in.distortion = {0, 0.5, 0, 0, 2.0};
  // r^2 = 0.0125: factor 1 + 0.5 r^4 + 2 r^6.
  const double r2 = 0.0125;
  const double factor = 1 + 0.5 * r2 * r2 + 2.0 * r2 * r2 * r2;
  double xd = 0, yd = 0;
  in.distortNormalized(0.1, -0.05, xd, yd);
  EXPECT_NEAR(xd, 0.1 * factor, 1e-15);
  EXPECT_NEAR(yd, -0.05 * factor, 1e-15);
}

TEST(CameraModel, RefusesPointsBehindTheCamera) {
  const Intrinsics in = simpleCamera();
  EXPECT_FALSE(in.project({1, 2, 0}).has_value());
  EXPECT_FALSE(in.project({1, 2, -5}).has_value());
}

TEST(CameraModel, UnprojectsWithoutDistortion) {
  const Intrinsics in = simpleCamera();
  const Vec3 ray = in.unprojectRay({370, 220});
  EXPECT_DOUBLE_EQ(ray.x, 0.1);
  EXPECT_DOUBLE_EQ(ray.y, -0.05);
  EXPECT_DOUBLE_EQ(ray.z, 1.0);
}

// unproject then project must give the pixel back over the whole image for
// the real Kinect v2 distortions.
double maxRoundTripError(const Intrinsics& in, int step) {
  double worst = 0;
  for (int v = 0; v < in.height; v += step) {
    for (int u = 0; u < in.width; u += step) {
      for (const PixelCoord px : {PixelCoord{static_cast<double>(u), static_cast<double>(v)},
                                  PixelCoord{in.width - 1.0, static_cast<double>(v)},
                                  PixelCoord{static_cast<double>(u), in.height - 1.0}}) {
        const Vec3 ray = in.unprojectRay(px);
        EXPECT_EQ(ray.z, 1.0);
        const auto back = in.project(ray * 800.0);  // any depth along the ray
        if (!back) {
          ADD_FAILURE() << "pixel (" << px.u << ", " << px.v << ") did not project back";
          return 1e9;
        }
        worst = std::max({worst, std::abs(back->u - px.u), std::abs(back->v - px.v)});
      }
    }
  }
  return worst;
}

TEST(CameraModel, UnprojectInvertsRealKinectV2Distortion) {
  for (const char* name : {"kinect2-196605135147.toml", "kinect2-299150235147.toml"}) {
    SCOPED_TRACE(name);
    const Result<CameraModel> camera = loadCameraFile(kCameras / name);
    ASSERT_TRUE(camera.ok()) << camera.error().message;
    ASSERT_TRUE(camera->depth.hasDistortion());
    EXPECT_LT(maxRoundTripError(camera->depth, 1), 1e-6);
    EXPECT_LT(maxRoundTripError(camera->color, 3), 1e-6);
  }
}

TEST(CameraModel, UnprojectMatchesADistortedProjection) {
  const Result<CameraModel> camera = loadCameraFile(kCameras / "kinect2-196605135147.toml");
  ASSERT_TRUE(camera.ok()) << camera.error().message;
  // A point at the image corner region: project, then the ray must be X/Z, Y/Z.
  const Vec3 point{-450, -380, 700};
  const auto px = camera->depth.project(point);
  ASSERT_TRUE(px.has_value());
  const Vec3 ray = camera->depth.unprojectRay(*px);
  EXPECT_NEAR(ray.x, point.x / point.z, 1e-9);
  EXPECT_NEAR(ray.y, point.y / point.z, 1e-9);
}

TEST(CameraModel, ColorPixelOfAppliesTranslation) {
  CameraModel model;
  model.depth = simpleCamera();
  model.color.width = 1920;
  model.color.height = 1080;
  model.color.fx = 1000;
  model.color.fy = 1100;
  model.color.cx = 960;
  model.color.cy = 540;
  model.translation_mm = {-52, 0, 0};
  // Xc = (100 - 52, -50, 1000): u = 1000 * 0.048 + 960, v = 1100 * -0.05 + 540.
  const auto p = model.colorPixelOf({100, -50, 1000});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->u, 1008.0, 1e-12);
  EXPECT_NEAR(p->v, 485.0, 1e-12);
  // On the depth axis the colour camera sees the point 52 mm to its left.
  const auto axis = model.colorPixelOf({0, 0, 2000});
  ASSERT_TRUE(axis.has_value());
  EXPECT_NEAR(axis->u, 960 - 1000 * 52.0 / 2000.0, 1e-12);  // 934
  EXPECT_NEAR(axis->v, 540, 1e-12);
}

TEST(CameraModel, ColorPixelOfAppliesRotation) {
  CameraModel model;
  model.depth = simpleCamera();
  model.color = simpleCamera();
  // 90 degrees about z: (x, y, z) -> (-y, x, z).
  model.rotation = Mat3{{0, -1, 0, 1, 0, 0, 0, 0, 1}};
  const auto p = model.colorPixelOf({100, -50, 1000});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->u, 500 * 0.05 + 320, 1e-12);
  EXPECT_NEAR(p->v, 400 * 0.1 + 240, 1e-12);
  EXPECT_FALSE(model.colorPixelOf({0, 0, -10}).has_value());
}

TEST(CameraModel, DetectsRegisteredColour) {
  CameraModel model;
  model.depth = simpleCamera();
  model.color = simpleCamera();
  EXPECT_TRUE(model.colorRegisteredToDepth());

  CameraModel moved = model;
  moved.translation_mm = {-52, 0, 0};
  EXPECT_FALSE(moved.colorRegisteredToDepth());

  CameraModel rotated = model;
  rotated.rotation.m[1] = 1e-6;
  EXPECT_FALSE(rotated.colorRegisteredToDepth());

  CameraModel bigger = model;
  bigger.color = model.depth.scaled(3, 3);
  EXPECT_FALSE(bigger.colorRegisteredToDepth());

  CameraModel other_focal = model;
  other_focal.color.fx = 501;
  EXPECT_FALSE(other_focal.colorRegisteredToDepth());

  CameraModel distorted = model;
  distorted.color.distortion[0] = 0.01;
  EXPECT_FALSE(distorted.colorRegisteredToDepth());
}

TEST(CameraModel, DetectsRegisteredColourInCameraFiles) {
  for (const char* name :
       {"pcl-milk-carton.toml", "tum-fr3-office.toml", "kinect2-overhead.toml"}) {
    const Result<CameraModel> camera = loadCameraFile(kCameras / name);
    ASSERT_TRUE(camera.ok()) << camera.error().message;
    EXPECT_TRUE(camera->colorRegisteredToDepth()) << name;
  }
  const Result<CameraModel> kinect = loadCameraFile(kCameras / "kinect2-196605135147.toml");
  ASSERT_TRUE(kinect.ok()) << kinect.error().message;
  EXPECT_FALSE(kinect->colorRegisteredToDepth());
}

TEST(CameraModel, ScalesAboutThePixelGridEdge) {
  Intrinsics in = simpleCamera();
  in.cx = 319.5;
  in.cy = 239.5;
  in.distortion = {0.1, 0, 0, 0, 0};
  const Intrinsics half = in.scaled(0.5, 0.5);
  EXPECT_EQ(half.width, 320);
  EXPECT_EQ(half.height, 240);
  EXPECT_DOUBLE_EQ(half.fx, 250);
  EXPECT_DOUBLE_EQ(half.fy, 200);
  // The centre of a 640-wide image (319.5) is the centre of a 320-wide one (159.5).
  EXPECT_DOUBLE_EQ(half.cx, 159.5);
  EXPECT_DOUBLE_EQ(half.cy, 119.5);
  EXPECT_EQ(half.distortion, in.distortion);
}

}  // namespace
}  // namespace lenslet

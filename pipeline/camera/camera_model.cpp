#include "pipeline/camera/camera_model.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace lenslet {

namespace {

// Fixed-point inversion contracts by roughly |r f'(r) / f(r)| per step, about
// 0.25 at the corners of a Kinect v2 IR image, so 20 steps reach 1e-12; the
// cap only matters for pathological distortion, the early exit for speed.
constexpr int kMaxUndistortIterations = 50;
constexpr double kUndistortStepTolerance = 1e-15;

}  // namespace

bool Intrinsics::hasDistortion() const {
  return std::any_of(distortion.begin(), distortion.end(), [](double k) { return k != 0.0; });
}

void Intrinsics::distortNormalized(double x, double y, double& xd, double& yd) const {
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
}

std::optional<PixelCoord> Intrinsics::project(const Vec3& point) const {
  if (!(point.z > 0.0)) {
    return std::nullopt;
  }
  const double x = point.x / point.z;
  const double y = point.y / point.z;
  double xd = x, yd = y;
  if (hasDistortion()) {
    distortNormalized(x, y, xd, yd);
  }
  return PixelCoord{fx * xd + cx, fy * yd + cy};
}

Vec3 Intrinsics::unprojectRay(const PixelCoord& pixel) const {
  const double xd = (pixel.u - cx) / fx;
  const double yd = (pixel.v - cy) / fy;
  if (!hasDistortion()) {
    return {xd, yd, 1.0};
  }
  // Same iteration as OpenCV's undistortPoints: x = (xd - tangential(x)) / radial(x).
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  double x = xd, y = yd;
  for (int i = 0; i < kMaxUndistortIterations; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    const double nx = (xd - dx) / radial;
    const double ny = (yd - dy) / radial;
    const double step = std::abs(nx - x) + std::abs(ny - y);
    x = nx;
    y = ny;
    if (step < kUndistortStepTolerance) {
      break;
    }
  }
  return {x, y, 1.0};
}

Intrinsics Intrinsics::scaled(double sx, double sy) const {
  Intrinsics out = *this;
  out.width = static_cast<int>(std::lround(width * sx));
  out.height = static_cast<int>(std::lround(height * sy));
  out.fx = fx * sx;
  out.fy = fy * sy;
  // Pixel centres sit at integer coordinates, so the image edge is at -0.5 and
  // the principal point scales about that edge, not about pixel 0's centre.
  out.cx = (cx + 0.5) * sx - 0.5;
  out.cy = (cy + 0.5) * sy - 0.5;
  return out;  // distortion acts on normalised coordinates and does not change
}

std::optional<PixelCoord> CameraModel::colorPixelOf(const Vec3& depth_point_mm) const {
  return color.project(rotation * depth_point_mm + translation_mm);
}

bool CameraModel::colorRegisteredToDepth() const {
  const bool same_intrinsics = depth.width == color.width && depth.height == color.height &&
                               depth.fx == color.fx && depth.fy == color.fy &&
                               depth.cx == color.cx && depth.cy == color.cy &&
                               depth.distortion == color.distortion;
  const Mat3 identity = Mat3::identity();
  const bool identity_rotation =
      std::equal(std::begin(rotation.m), std::end(rotation.m), std::begin(identity.m));
  return same_intrinsics && identity_rotation && translation_mm == Vec3{};
}

}  // namespace lenslet

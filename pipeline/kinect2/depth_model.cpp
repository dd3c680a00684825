#include "pipeline/kinect2/depth_model.h"

#include <cfloat>
#include <cmath>

#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2::model {
namespace {

// Solves distort(xu, yu) = (xd, yd) by Newton's method (5.1). Returns false
// if it did not converge in 100 iterations.
bool undistort(const DepthCameraParams& p, double xd, double yd, double& xu, double& yu) {
  const double k1 = p.k1, k2 = p.k2, k3 = p.k3, p1 = p.p1, p2 = p.p2;
  double x = xd, y = yd;
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double r2 = x * x + y * y;
    const double k = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dk_dr2 = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // dK/d(r^2)
    const double fx = x * k + p2 * (r2 + 2 * x * x) + 2 * p1 * x * y - xd;
    const double fy = y * k + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd;
    const double jxx = k + 2 * x * x * dk_dr2 + 6 * p2 * x + 2 * p1 * y;
    const double jxy = 2 * x * y * dk_dr2 + 2 * p2 * y + 2 * p1 * x;
    const double jyx = jxy;
    const double jyy = k + 2 * y * y * dk_dr2 + 6 * p1 * y + 2 * p2 * x;
    const double det = jxx * jyy - jxy * jyx;
    if (det == 0 || !std::isfinite(det)) {
      break;
    }
    const double step_x = (jyy * fx - jxy * fy) / det;
    const double step_y = (jxx * fy - jyx * fx) / det;
    x -= step_x;
    y -= step_y;
    if (std::abs(step_x) <= 16 * DBL_EPSILON && std::abs(step_y) <= 16 * DBL_EPSILON) {
      xu = x;
      yu = y;
      return true;
    }
  }
  xu = x;
  yu = y;
  return false;
}

}  // namespace

XZTables computeXZTables(const DepthCameraParams& p) {
  XZTables t;
  t.x.resize(std::size_t{kDepthWidth} * kDepthHeight);
  t.z.resize(t.x.size());
  for (int j = 0; j < kDepthHeight; ++j) {
    for (int i = 0; i < kDepthWidth; ++i) {
      const double xd = (i + 0.5 - p.cx) / p.fx;
      const double yd = (j + 0.5 - p.cy) / p.fy;
      double xu = xd, yu = yd;
      if (!undistort(p, xd, yd, xu, yu)) {
        ++t.unconverged;
      }
      const std::size_t index = std::size_t(j) * kDepthWidth + std::size_t(i);
      t.x[index] = float(8192.0 * xu);
      t.z[index] = float((6250.0 / 3.0) / std::sqrt(xu * xu + yu * yu + 1.0));
    }
  }
  return t;
}

}  // namespace lenslet::kinect2::model

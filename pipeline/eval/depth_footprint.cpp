#include "pipeline/eval/depth_footprint.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace lenslet {

namespace {

// The ray at a fractional pixel position: bilinear between the table's
// rays, extrapolated linearly beyond the outer pixel centres.
Vec3 rayAt(const DepthRayTable& rays, double x, double y) {
  const int i = std::clamp(static_cast<int>(std::floor(x)), 0, rays.width() - 2);
  const int j = std::clamp(static_cast<int>(std::floor(y)), 0, rays.height() - 2);
  const double fx = x - i, fy = y - j;
  const Vec3 top = rays.ray(i, j) * (1.0 - fx) + rays.ray(i + 1, j) * fx;
  const Vec3 bottom = rays.ray(i, j + 1) * (1.0 - fx) + rays.ray(i + 1, j + 1) * fx;
  return top * (1.0 - fy) + bottom * fy;
}

}  // namespace

cv::Mat depthFootprintMask(const cv::Mat& depth_mm, const DepthRayTable& rays,
                           const DisplayMapping& map, double near_mm, double far_mm,
                           const DisplayGeometry& display) {
  if (depth_mm.type() != CV_32FC1 || depth_mm.cols != rays.width() ||
      depth_mm.rows != rays.height()) {
    throw std::invalid_argument("depthFootprintMask: depth image does not match the ray table");
  }
  cv::Mat mask(display.eiaHeight(), display.eiaWidth(), CV_8UC1, cv::Scalar(0));
  const double p = display.lensPitch();
  const double g = display.gap();
  const int nx = display.lensesX(), ny = display.lensesY();
  constexpr int kShift = 8;  // sub-pixel bits of the polygon fill
  constexpr double kUnit = 1 << kShift;
  const std::array<std::array<int, 2>, 4> corners = {{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
  for (int v = 0; v < depth_mm.rows; ++v) {
    const float* row = depth_mm.ptr<float>(v);
    for (int u = 0; u < depth_mm.cols; ++u) {
      const double z = row[u];
      if (!(z > 0.0 && z >= near_mm && z <= far_mm)) {
        continue;
      }
      std::array<Vec3, 4> tile;
      double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300, reach = 0.0;
      for (size_t k = 0; k < 4; ++k) {
        const Vec3 ray = rayAt(rays, u + 0.5 * corners[k][0], v + 0.5 * corners[k][1]);
        tile[k] = map.toDisplay(ray * z);
        if (tile[k].z == 0.0) {
          return mask;  // a point on the lens plane projects nowhere; never at our mappings
        }
        x_lo = std::min(x_lo, tile[k].x);
        x_hi = std::max(x_hi, tile[k].x);
        y_lo = std::min(y_lo, tile[k].y);
        y_hi = std::max(y_hi, tile[k].y);
        reach = std::max(reach, p * std::abs(tile[k].z) / (2.0 * g));
      }
      // The lenses whose cell the tile's projection can reach (as for a
      // point, PointCloudEiaRenderer), one lens more on each side for the
      // tile's own extent.
      const int i_lo = std::max(0, static_cast<int>(std::floor((x_lo - reach) / p + nx * 0.5)) - 1);
      const int i_hi =
          std::min(nx - 1, static_cast<int>(std::ceil((x_hi + reach) / p + nx * 0.5)) + 1);
      const int j_lo = std::max(0, static_cast<int>(std::floor(ny * 0.5 - (y_hi + reach) / p)) - 1);
      const int j_hi =
          std::min(ny - 1, static_cast<int>(std::ceil(ny * 0.5 - (y_lo - reach) / p)) + 1);
      for (int j = j_lo; j <= j_hi; ++j) {
        for (int i = i_lo; i <= i_hi; ++i) {
          const LensIndex lens{i, j};
          const PixelSpan cols = display.columnSpan(i), rws = display.rowSpan(j);
          std::array<cv::Point, 4> poly;
          double px_lo = 1e300, px_hi = -1e300, py_lo = 1e300, py_hi = -1e300;
          for (size_t k = 0; k < 4; ++k) {
            const Vec3 q = display.projectThroughLens(tile[k], lens);
            const double px = display.pixelCoordX(q.x) - cols.begin;
            const double py = display.pixelCoordY(q.y) - rws.begin;
            px_lo = std::min(px_lo, px);
            px_hi = std::max(px_hi, px);
            py_lo = std::min(py_lo, py);
            py_hi = std::max(py_hi, py);
            poly[k] = cv::Point(static_cast<int>(std::lround(px * kUnit)),
                                static_cast<int>(std::lround(py * kUnit)));
          }
          // Pixel centres sit at integers: the cell spans [-0.5, size - 0.5).
          if (px_hi < -0.5 || py_hi < -0.5 || px_lo > cols.size() - 0.5 ||
              py_lo > rws.size() - 0.5) {
            continue;
          }
          cv::Mat cell = mask(cv::Rect(cols.begin, rws.begin, cols.size(), rws.size()));
          cv::fillConvexPoly(cell, poly.data(), 4, cv::Scalar(255), cv::LINE_8, kShift);
        }
      }
    }
  }
  return mask;
}

}  // namespace lenslet

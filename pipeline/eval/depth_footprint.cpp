#include "pipeline/eval/depth_footprint.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "pipeline/mesh/depth_discontinuity.h"

namespace lenslet {

namespace {

// Whether (x, y) lies in the quad (a, b, c, d), convex, in either winding;
// its edges count as inside.
bool insideQuad(const std::array<double, 4>& qx, const std::array<double, 4>& qy, double x,
                double y) {
  bool positive = false, negative = false;
  for (size_t k = 0; k < 4; ++k) {
    const size_t n = (k + 1) % 4;
    const double cross = (qx[n] - qx[k]) * (y - qy[k]) - (qy[n] - qy[k]) * (x - qx[k]);
    positive = positive || cross > 0.0;
    negative = negative || cross < 0.0;
  }
  return !(positive && negative);
}

}  // namespace

cv::Mat depthFootprintMask(const cv::Mat& depth_mm, const DepthRayTable& rays,
                           const DisplayMapping& map, double near_mm, double far_mm,
                           const DisplayGeometry& display, const MeshSpec& mesh) {
  if (depth_mm.type() != CV_32FC1 || depth_mm.cols != rays.width() ||
      depth_mm.rows != rays.height()) {
    throw std::invalid_argument("depthFootprintMask: depth image does not match the ray table");
  }
  cv::Mat mask(display.eiaHeight(), display.eiaWidth(), CV_8UC1, cv::Scalar(0));
  const double p = display.lensPitch();
  const double g = display.gap();
  const int nx = display.lensesX(), ny = display.lensesY();
  const DepthDiscontinuityRule rule(mesh);
  const std::array<std::array<int, 2>, 4> corners = {{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
  for (int v = 0; v < depth_mm.rows; ++v) {
    const float* row = depth_mm.ptr<float>(v);
    for (int u = 0; u < depth_mm.cols; ++u) {
      const double z = row[u];
      if (!(z > 0.0 && z >= near_mm && z <= far_mm)) {
        continue;
      }
      const auto sameSurface = [&](int nu, int nv) {
        if (nu < 0 || nv < 0 || nu >= depth_mm.cols || nv >= depth_mm.rows) {
          return false;
        }
        const double zn = depth_mm.at<float>(nv, nu);
        const Vec3 a = rays.ray(u, v), b = rays.ray(nu, nv);
        return zn > 0.0 && zn >= near_mm && zn <= far_mm &&
               rule.continuous(z, zn, std::hypot(a.x - b.x, a.y - b.y));
      };
      // A flying pixel (a mixture of two surfaces, docs/spec/kinect2-noise.md)
      // lies on neither: a reading with readings around it but on the
      // surface of none of them covers nothing.
      bool any_neighbour = false, any_same = false;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const int nu = u + du, nv = v + dv;
          if ((du == 0 && dv == 0) || nu < 0 || nv < 0 || nu >= depth_mm.cols ||
              nv >= depth_mm.rows) {
            continue;
          }
          const double zn = depth_mm.at<float>(nv, nu);
          any_neighbour = any_neighbour || (zn > 0.0 && zn >= near_mm && zn <= far_mm);
          any_same = any_same || sameSurface(nu, nv);
        }
      }
      if (any_neighbour && !any_same) {
        continue;
      }
      std::array<Vec3, 4> tile;
      double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300, reach = 0.0;
      for (size_t k = 0; k < 4; ++k) {
        const int du = corners[k][0], dv = corners[k][1];
        const Vec3 ray = rays.rayAt(u + 0.5 * du, v + 0.5 * dv);
        // The corner is shared with the neighbours around it that lie on the
        // same surface (by the Kinect's noise, as the mesh decides it): its
        // depth is their mean, so that the tiles of a slanted or grazing
        // surface meet instead of leaving steps between them.
        double sum = z;
        int count = 1;
        for (const auto& [nu, nv] :
             {std::pair{u + du, v}, std::pair{u, v + dv}, std::pair{u + du, v + dv}}) {
          if (sameSurface(nu, nv)) {
            sum += depth_mm.at<float>(nv, nu);
            ++count;
          }
        }
        tile[k] = map.toDisplay(ray * (sum / count));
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
          std::array<double, 4> qx{}, qy{};
          double px_lo = 1e300, px_hi = -1e300, py_lo = 1e300, py_hi = -1e300;
          for (size_t k = 0; k < 4; ++k) {
            const Vec3 q = display.projectThroughLens(tile[k], lens);
            qx[k] = display.pixelCoordX(q.x) - cols.begin;
            qy[k] = display.pixelCoordY(q.y) - rws.begin;
            px_lo = std::min(px_lo, qx[k]);
            px_hi = std::max(px_hi, qx[k]);
            py_lo = std::min(py_lo, qy[k]);
            py_hi = std::max(py_hi, qy[k]);
          }
          // A pixel is covered when its centre (at integer coordinates) lies
          // in the projected tile, as a display ray through it would hit it.
          const int x0 = std::max(0, static_cast<int>(std::ceil(px_lo)));
          const int x1 = std::min(cols.size() - 1, static_cast<int>(std::floor(px_hi)));
          const int y0 = std::max(0, static_cast<int>(std::ceil(py_lo)));
          const int y1 = std::min(rws.size() - 1, static_cast<int>(std::floor(py_hi)));
          for (int y = y0; y <= y1; ++y) {
            uint8_t* out = mask.ptr<uint8_t>(rws.begin + y) + cols.begin;
            for (int x = x0; x <= x1; ++x) {
              if (insideQuad(qx, qy, x, y)) {
                out[x] = 255;
              }
            }
          }
        }
      }
    }
  }
  return mask;
}

}  // namespace lenslet

#include "sim/world/ground_truth.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

namespace lenslet::sim {

bool visibleFromCamera(const WorldTracer& world, const Vec3& point_mm) {
  const double distance = norm(point_mm);
  if (!(distance > 0.0)) {
    return false;
  }
  // The camera's ray to the point may meet its own surface a hair early or
  // late (tessellation, float rounding): 1 mm is far below any gap between
  // two surfaces of our scenes.
  constexpr double kToleranceMm = 1.0;
  const auto blocker =
      world.trace(Vec3{0, 0, 0}, point_mm / distance, 0.0, distance - kToleranceMm);
  return !blocker.has_value();
}

double cameraIncidenceDeg(const Vec3& point_mm, const Vec3& normal) {
  const double distance = norm(point_mm);
  if (!(distance > 0.0)) {
    return 90.0;
  }
  const double c = std::min(1.0, std::abs(dot(normal, point_mm)) / (distance * norm(normal)));
  return std::acos(c) * 180.0 / std::numbers::pi;
}

cv::Mat renderGroundTruthEia(const WorldTracer& world, const DisplayGeometry& display,
                             const DisplayMapping& map, const RenderSpec& spec, ThreadPool& pool,
                             double near_mm, double far_mm, GroundTruth reference,
                             double max_incidence_deg) {
  cv::Mat eia(display.eiaHeight(), display.eiaWidth(), CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Vec3b background(spec.background_rgb[2], spec.background_rgb[1],
                             spec.background_rgb[0]);
  const bool orthoscopic = spec.pickup == Pickup::Orthoscopic;

  // The world's front-most display z: the corners of its box, mapped (the
  // map is affine, so the box's image is bounded by its corners' images).
  const Aabb box = world.bounds();
  double front_z = 1.0;
  if (!box.empty()) {
    front_z = -1e300;
    for (int k = 0; k < 8; ++k) {
      const Vec3 corner{(k & 1) ? box.hi.x : box.lo.x, (k & 2) ? box.hi.y : box.lo.y,
                        (k & 4) ? box.hi.z : box.lo.z};
      front_z = std::max(front_z, map.toDisplay(corner).z);
    }
    front_z += 1.0;
  }

  const size_t lenses = static_cast<size_t>(display.lensesX()) * display.lensesY();
  pool.parallelFor(lenses, [&](size_t begin, size_t end) {
    std::vector<WorldRay> rays;
    std::vector<std::optional<SurfaceSample>> hits;
    std::vector<std::pair<int, int>> pixels;
    for (size_t k = begin; k < end; ++k) {
      const LensIndex lens{static_cast<int>(k % static_cast<size_t>(display.lensesX())),
                           static_cast<int>(k / static_cast<size_t>(display.lensesX()))};
      const PixelSpan cols = display.columnSpan(lens.i);
      const PixelSpan rows = display.rowSpan(lens.j);
      const Vec3 c = display.lensCenter(lens);
      rays.clear();
      pixels.clear();
      for (int y = rows.begin; y < rows.end; ++y) {
        for (int x = cols.begin; x < cols.end; ++x) {
          const Vec3 q = display.pixelCenter({x, y});
          const Vec3 d = normalized(c - q);
          // Display-space line: from in front of everything back along -d
          // (orthoscopic), or from the lens centre along +d (direct pickup).
          const Vec3 o = orthoscopic ? c + d * (front_z / d.z) : c;
          const Vec3 dir = orthoscopic ? -d : d;
          const Vec3 origin = map.toCamera(o);
          rays.push_back(WorldRay{origin, normalized(map.toCamera(o + dir) - origin)});
          pixels.emplace_back(x, y);
        }
      }
      hits.resize(rays.size());
      world.traceMany(rays, hits);
      // Surfaces outside the working depth range are not part of the
      // displayed model (a capture drops them too), nor, for the
      // camera references, surfaces the camera cannot see (or measure):
      // look past them.
      const auto shown = [&](const SurfaceSample& s) {
        if (!(s.point_mm.z >= near_mm && s.point_mm.z <= far_mm)) {
          return false;
        }
        if (reference == GroundTruth::CameraMeasured &&
            cameraIncidenceDeg(s.point_mm, s.normal) > max_incidence_deg) {
          return false;
        }
        return reference == GroundTruth::Full || visibleFromCamera(world, s.point_mm);
      };
      for (size_t p = 0; p < rays.size(); ++p) {
        for (int pass = 0; pass < 16 && hits[p] && !shown(*hits[p]); ++pass) {
          hits[p] = world.trace(rays[p].origin_mm, rays[p].dir, hits[p]->t + 1e-3);
        }
        if (hits[p] && !shown(*hits[p])) {
          hits[p].reset();
        }
      }
      for (size_t p = 0; p < pixels.size(); ++p) {
        eia.at<cv::Vec3b>(pixels[p].second, pixels[p].first) =
            hits[p] ? hits[p]->color : background;
      }
    }
  });
  return eia;
}

}  // namespace lenslet::sim

#include "pipeline/optics/display_mapping.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/mesh/grid_mesh.h"

namespace lenslet {

namespace {

double percentile(std::vector<double>& values, double fraction) {
  const size_t k = static_cast<size_t>(fraction * static_cast<double>(values.size() - 1) + 0.5);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

double blend(double previous, double current, double smoothing) {
  return smoothing * previous + (1.0 - smoothing) * current;
}

}  // namespace

std::optional<SubjectStats> measureSubject(const cv::Mat& depth_mm, const DepthRayTable& rays,
                                           const MappingSpec& spec) {
  // Every second pixel in each direction is plenty for percentiles and keeps
  // this a small fraction of the frame time.
  std::vector<double> xs, ys, zs;
  const size_t expected = static_cast<size_t>(depth_mm.total() / 4 + 1);
  xs.reserve(expected);
  ys.reserve(expected);
  zs.reserve(expected);
  for (int v = 0; v < depth_mm.rows; v += 2) {
    const float* row = depth_mm.ptr<float>(v);
    for (int u = 0; u < depth_mm.cols; u += 2) {
      const double z = row[u];
      if (!(z > 0.0) || z < spec.near_mm || z > spec.far_mm) {
        continue;
      }
      const Vec3& r = rays.ray(u, v);
      xs.push_back(r.x * z);
      ys.push_back(r.y * z);
      zs.push_back(z);
    }
  }
  if (zs.empty()) {
    return std::nullopt;
  }
  SubjectStats stats;
  stats.valid_points = zs.size();
  stats.lo_mm = {percentile(xs, 0.02), percentile(ys, 0.02), percentile(zs, 0.02)};
  stats.hi_mm = {percentile(xs, 0.98), percentile(ys, 0.98), percentile(zs, 0.98)};
  stats.median_mm = {percentile(xs, 0.5), percentile(ys, 0.5), percentile(zs, 0.5)};
  return stats;
}

double paperLateralScale(const DisplayGeometry& display, double fx, double anchor_z_mm) {
  const double reconstructed_pixel =
      display.centralDepthPlane() * display.pixelPitch() / display.gap();
  return reconstructed_pixel * fx / anchor_z_mm;
}

DisplayMapping computeMapping(const MappingSpec& spec, const DisplayGeometry& display,
                              const std::optional<SubjectStats>& stats, double depth_fx,
                              double central_depth_mm,
                              const std::optional<DisplayMapping>& previous) {
  if (!stats && previous) {
    DisplayMapping kept = *previous;
    kept.central_depth_mm = central_depth_mm;
    return kept;
  }

  DisplayMapping map;
  map.central_depth_mm = central_depth_mm;
  map.anchor_mm =
      (spec.anchor == AnchorMode::Auto && stats) ? stats->median_mm : spec.fixed_anchor_mm;

  switch (spec.scale) {
    case ScaleMode::Fill: {
      if (stats) {
        const double extent =
            std::max(stats->hi_mm.x - stats->lo_mm.x, stats->hi_mm.y - stats->lo_mm.y);
        const double array_side =
            std::min(display.lensesX(), display.lensesY()) * display.lensPitch();
        map.scale = extent > 0 ? spec.fill_fraction * array_side / extent : spec.fixed_scale;
      } else {
        map.scale = spec.fixed_scale;
      }
      break;
    }
    case ScaleMode::Paper:
      map.scale = paperLateralScale(display, depth_fx, map.anchor_mm.z);
      break;
    case ScaleMode::Fixed:
      map.scale = spec.fixed_scale;
      break;
  }

  map.depth_scale = map.scale * spec.depth_gain;
  if (stats) {
    const double depth_extent = stats->hi_mm.z - stats->lo_mm.z;
    if (depth_extent > 0 && map.depth_scale * depth_extent > spec.max_depth_extent_mm) {
      map.depth_scale = spec.max_depth_extent_mm / depth_extent;
    }
  }

  if (previous && spec.smoothing > 0) {
    const double a = spec.smoothing;
    map.anchor_mm = {blend(previous->anchor_mm.x, map.anchor_mm.x, a),
                     blend(previous->anchor_mm.y, map.anchor_mm.y, a),
                     blend(previous->anchor_mm.z, map.anchor_mm.z, a)};
    map.scale = blend(previous->scale, map.scale, a);
    map.depth_scale = blend(previous->depth_scale, map.depth_scale, a);
  }
  return map;
}

}  // namespace lenslet

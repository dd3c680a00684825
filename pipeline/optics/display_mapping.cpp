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

// `centre` moved as little as possible so that [lo, hi] lies within
// `half` of it (the middle of the two when the span is wider than 2 half).
double keepInside(double centre, double lo, double hi, double half) {
  const double from = hi - half, to = lo + half;
  return from <= to ? std::clamp(centre, from, to) : 0.5 * (lo + hi);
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
  stats.outer_lo_mm = {percentile(xs, 0.005), percentile(ys, 0.005), percentile(zs, 0.005)};
  stats.outer_hi_mm = {percentile(xs, 0.995), percentile(ys, 0.995), percentile(zs, 0.995)};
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
      if (!stats) {
        map.scale = spec.fixed_scale;
        break;
      }
      // The framed window: the subject's width, and its height from the top
      // (camera y points down), cropped for a subject taller than both
      // frame_height_mm and what the array's shape shows at its width.
      const double array_w = display.lensesX() * display.lensPitch();
      const double array_h = display.lensesY() * display.lensPitch();
      const double width = stats->hi_mm.x - stats->lo_mm.x;
      double height = stats->hi_mm.y - stats->lo_mm.y;
      if (spec.frame_height_mm > 0) {
        height = std::min(height, std::max(spec.frame_height_mm, width * array_h / array_w));
      }
      const double fit = std::min(width > 0 ? array_w / width : HUGE_VAL,
                                  height > 0 ? array_h / height : HUGE_VAL);
      map.scale = std::isfinite(fit) ? spec.fill_fraction * fit : spec.fixed_scale;
      if (spec.anchor == AnchorMode::Auto) {
        // The median point (where the subject's mass is), moved only as far
        // as it takes to keep the window inside the array with half the
        // fill margin to spare.
        const double inside = 0.5 * (1.0 + spec.fill_fraction);
        const double half_w = 0.5 * inside * array_w / map.scale;
        const double half_h = 0.5 * inside * array_h / map.scale;
        const bool cropped = height < stats->hi_mm.y - stats->lo_mm.y;
        const double top = stats->outer_lo_mm.y;
        const double bottom = cropped ? stats->lo_mm.y + height : stats->outer_hi_mm.y;
        map.anchor_mm.x =
            keepInside(map.anchor_mm.x, stats->outer_lo_mm.x, stats->outer_hi_mm.x, half_w);
        map.anchor_mm.y = keepInside(map.anchor_mm.y, top, bottom, half_h);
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

#pragma once
// The camera-to-display map of docs/spec/optics.md §6:
//   x = s (X - X0),   y = -s (Y - Y0),   z = z_c - s_z (Z - Z0)
// It keeps depth order (nearer the camera is nearer the viewer) and is a proper
// rotation plus scaling, so nothing is mirrored.

#include <optional>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/vec3.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/optics/mapping_spec.h"

namespace lenslet {

class DepthRayTable;

struct DisplayMapping {
  Vec3 anchor_mm{0, 0, 1000};      // (X0, Y0, Z0), camera frame
  double scale = 0.1;              // s
  double depth_scale = 0.1;        // s_z
  double central_depth_mm = 43.0;  // z_c

  Vec3 toDisplay(const Vec3& camera_mm) const {
    return {scale * (camera_mm.x - anchor_mm.x), -scale * (camera_mm.y - anchor_mm.y),
            central_depth_mm - depth_scale * (camera_mm.z - anchor_mm.z)};
  }
  Vec3 toCamera(const Vec3& display_mm) const {
    return {display_mm.x / scale + anchor_mm.x, -display_mm.y / scale + anchor_mm.y,
            anchor_mm.z - (display_mm.z - central_depth_mm) / depth_scale};
  }
};

// Robust statistics of a frame's valid points inside the working range.
struct SubjectStats {
  Vec3 median_mm;     // the anchor of the paper's scale
  Vec3 lo_mm, hi_mm;  // 2nd and 98th percentiles per axis: the subject's extent
  // 0.5th and 99.5th: its outline, which the framing keeps inside the array
  // (the 2nd percentile of y lies a few cm below the top of a head).
  Vec3 outer_lo_mm, outer_hi_mm;
  size_t valid_points = 0;
};

// nullopt when no depth pixel lies in [spec.near_mm, spec.far_mm].
std::optional<SubjectStats> measureSubject(const cv::Mat& depth_mm, const DepthRayTable& rays,
                                           const MappingSpec& spec);

// The paper's lateral scale: a depth pixel at the anchor (Z0 / fx mm wide)
// maps to OP = z_CDP P_D / g, so s = OP fx / Z0.
double paperLateralScale(const DisplayGeometry& display, double fx, double anchor_z_mm);

// Chooses anchor, s and s_z for a frame. With scale Fill the subject's
// extent (its width, and its height cropped from the top as
// spec.frame_height_mm says) fits into fill_fraction of the array; with
// anchor Auto as well, the anchor is the median point moved just enough to
// keep that window inside, so a visitor's head is never cut. Otherwise the
// anchor is the median point (Auto) or the fixed one. `previous` (live
// video) is blended in with spec.smoothing so that the image does not
// breathe. Without valid depth, returns `previous` if given, else a mapping
// with the fixed anchor.
DisplayMapping computeMapping(const MappingSpec& spec, const DisplayGeometry& display,
                              const std::optional<SubjectStats>& stats, double depth_fx,
                              double central_depth_mm,
                              const std::optional<DisplayMapping>& previous = std::nullopt);

}  // namespace lenslet

#pragma once
// The reference EIA of a synthetic world: the same display rays as
// PolygonEiaRenderer (docs/spec/optics.md §4), traced against the
// scene's exact geometry with its full-resolution textures instead of a
// captured frame's mesh and colour image. With the mapping of a captured
// frame (FrameResult::mapping) the two are comparable pixel for pixel.

#include <limits>

#include <opencv2/core/mat.hpp>

#include "pipeline/optics/display_geometry.h"
#include "pipeline/optics/display_mapping.h"
#include "pipeline/render/render_spec.h"
#include "pipeline/render/thread_pool.h"
#include "sim/world/world_tracer.h"

namespace lenslet::sim {

// For each EIA pixel q under lens c: L(t) = c + t d, d = normalized(c - q).
// Orthoscopic: the surface nearest the viewer along L (traced from in front
// of the whole world along -d); direct: the first hit from c along +d. The
// display-space line is mapped to the camera (= world) frame with
// map.toCamera. Misses give spec.background_rgb; pixels outside every lens
// cell are black. Surfaces whose camera depth Z lies outside [near_mm,
// far_mm] (the mapping's working range, which a capture drops as well) are
// looked through. Returns CV_8UC3 BGR, eiaHeight x eiaWidth.
// Runs on: the calling thread plus the pool's workers.
//
// reference CameraVisible keeps only the surface points that the camera
// sees from its centre (the world frame's origin). The others (tops, backs,
// the regions an object hides) are looked through like surfaces outside the
// working range.
//
// reference CameraMeasured keeps, of those, the points the depth camera
// also measures: the camera's ray meets the surface at no more than
// max_incidence_deg from its normal. A time-of-flight camera returns no
// depth beyond that (docs/spec/kinect2-noise.md, "Invalid pixels"; the
// simulated Kinect v2 drops them at Kinect2SimSpec::max_incidence_deg), and
// a surface seen that obliquely covers almost no depth pixels however large
// the display shows it (the display's depth scale is flatter than its
// lateral one, so it turns such faces toward the viewer). This is what a
// capture could hold at best.
enum class GroundTruth { Full, CameraVisible, CameraMeasured };
cv::Mat renderGroundTruthEia(const WorldTracer& world, const DisplayGeometry& display,
                             const DisplayMapping& map, const RenderSpec& spec, ThreadPool& pool,
                             double near_mm = 0.0,
                             double far_mm = std::numeric_limits<double>::infinity(),
                             GroundTruth reference = GroundTruth::Full,
                             double max_incidence_deg = 80.0);

// Whether the camera at the world's origin sees `point_mm` (a point on a
// surface of `world`): nothing lies between them.
bool visibleFromCamera(const WorldTracer& world, const Vec3& point_mm);

// The angle (degrees) between the camera's ray to `point_mm` and the
// surface's `normal` there (either side).
double cameraIncidenceDeg(const Vec3& point_mm, const Vec3& normal);

}  // namespace lenslet::sim

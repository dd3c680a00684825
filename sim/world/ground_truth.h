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
// sees from its centre (the world frame's origin): what a capture could
// hold at best. The others (tops, backs, the regions an object hides) are
// looked through like surfaces outside the working range.
enum class GroundTruth { Full, CameraVisible };
cv::Mat renderGroundTruthEia(const WorldTracer& world, const DisplayGeometry& display,
                             const DisplayMapping& map, const RenderSpec& spec, ThreadPool& pool,
                             double near_mm = 0.0,
                             double far_mm = std::numeric_limits<double>::infinity(),
                             GroundTruth reference = GroundTruth::Full);

// Whether the camera at the world's origin sees `point_mm` (a point on a
// surface of `world`): nothing lies between them.
bool visibleFromCamera(const WorldTracer& world, const Vec3& point_mm);

}  // namespace lenslet::sim

#pragma once
// The footprint of a depth image's valid pixels on the EIA, as the display
// would show them if each pixel were a small flat tile: the pixel's square
// (its corners half a pixel from its centre; a corner at the mean depth of
// the pixels around it that lie on the same surface by the Kinect's noise,
// DepthDiscontinuityRule with `mesh`'s settings, else at the pixel's own
// depth) mapped to the display and projected through every lens whose cell it reaches, filled.
// A flying pixel (a reading with valid neighbours but on the surface of
// none) has no tile. Unlike the point cloud's one EIA pixel per point and lens, it covers a
// grazing surface without gaps and leaves a missing depth pixel open.

#include <opencv2/core/mat.hpp>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/mesh/mesh_spec.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/optics/display_mapping.h"

namespace lenslet {

// CV_8UC1 mask (255 = covered) at the EIA size. A pixel counts when its
// depth is in [near_mm, far_mm], as the mesh builders take it. Throws
// std::invalid_argument when the depth image does not match the ray table.
cv::Mat depthFootprintMask(const cv::Mat& depth_mm, const DepthRayTable& rays,
                           const DisplayMapping& map, double near_mm, double far_mm,
                           const DisplayGeometry& display, const MeshSpec& mesh = MeshSpec{});

}  // namespace lenslet

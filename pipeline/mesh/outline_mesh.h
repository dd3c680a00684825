#pragma once
// The polygon-outline model: the grid triangulation without skins and
// without erosion, on the grid mesh's fixed topology (so both tracers and the
// refit work unchanged).
//
// - Cuts: an edge between two readings is kept only when they can belong to
//   one surface by the Kinect's noise (DepthDiscontinuityRule); a triangle
//   needs all three edges.
// - Outline: a point of the point cloud covers its pixel's footprint, a mesh
//   between pixel centres stops half a pixel short of it. So every vertex
//   on the mesh's boundary is moved half a pixel outward (at its own depth):
//   - a pixel without depth next to the surface becomes an extension vertex
//     halfway between it and its surface neighbours (the nearest surface
//     where several meet), and the triangles it closes are kept; a lone
//     pixel becomes a small splat of its footprint, a one-pixel hole is
//     closed;
//   - a valid vertex cut from a neighbour (a depth edge) is pushed half a
//     pixel toward it.
// - A valid reading cut from every valid neighbour (a flying pixel between
//   two surfaces) is taken as having no depth.
// Nothing is ever extended across a cut, so no skin comes back.

#include "pipeline/mesh/grid_mesh.h"

namespace lenslet {

void buildOutlineMesh(const cv::Mat& depth_mm, const DepthRayTable& rays, const DisplayMapping& map,
                      const MappingSpec& range, const MeshSpec& spec, GridMesh& mesh);

}  // namespace lenslet

#pragma once
// The colour-image pixel of every mesh vertex, computed once per frame right
// after the mesh, so that shading interpolates a hit's colour coordinate from
// its triangle's three instead of projecting every hit (docs/PERFORMANCE.md,
// "Shading and colour"). Linear interpolation of the projection over one grid
// cell is within a few thousandths of a colour pixel of the exact per-hit
// projection (tests/pipeline/render/hit_shading_test.cpp derives the bound).

#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/color_projection.h"
#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/optics/display_mapping.h"
#include "pipeline/render/thread_pool.h"

namespace lenslet {

// uv: 2 floats per vertex (u, v in the colour image's pixels), NaN where the
// projection has none or where `occluded` (CV_8UC1 of the mesh's grid size,
// may be empty) marks the vertex's depth pixel as hidden from the colour
// camera. Throws std::invalid_argument if `occluded` has another size.
// Runs on: the calling thread plus the pool's workers.
void computeVertexColorCoords(const GridMesh& mesh, const DisplayMapping& map,
                              const ColorProjection& projection, const cv::Mat& occluded,
                              ThreadPool& pool, std::vector<float>& uv);

}  // namespace lenslet

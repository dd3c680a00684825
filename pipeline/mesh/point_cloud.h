#pragma once
// The point-cloud model of the paper's baseline: one display-space point per
// valid depth pixel, with one colour each (the colour camera sampled at the
// point, so the colour resolution is that of the depth grid).

#include <vector>

#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/render/color_sampler.h"

namespace lenslet {

struct PointCloud {
  std::vector<Vec3> positions;  // display frame, mm
  std::vector<Bgr> colors;
  void clear() {
    positions.clear();
    colors.clear();
  }
};

// Points whose colour cannot be sampled (outside the colour image) are left out.
void buildPointCloud(const GridMesh& mesh, const ColorSampler& color, PointCloud& cloud);

// Per-vertex colours of a mesh (for export), black where no colour maps.
std::vector<uint8_t> meshVertexColorsRgb(const GridMesh& mesh, const ColorSampler& color);

}  // namespace lenslet

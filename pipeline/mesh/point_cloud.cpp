#include "pipeline/mesh/point_cloud.h"

namespace lenslet {

void buildPointCloud(const GridMesh& mesh, const ColorSampler& color, PointCloud& cloud) {
  cloud.clear();
  cloud.positions.reserve(mesh.vertexCount());
  cloud.colors.reserve(mesh.vertexCount());
  for (size_t k = 0; k < mesh.vertexCount(); ++k) {
    if (!mesh.vertex_valid[k]) {
      continue;
    }
    const Vec3 p = mesh.vertex(k);
    if (auto bgr = color.atDisplayPoint(p); bgr) {
      cloud.positions.push_back(p);
      cloud.colors.push_back(*bgr);
    }
  }
}

std::vector<uint8_t> meshVertexColorsRgb(const GridMesh& mesh, const ColorSampler& color) {
  std::vector<uint8_t> rgb(3 * mesh.vertexCount(), 0);
  // Valid vertices, and those a kept triangle uses (polygon-outline's
  // extension vertices have no depth of their own but a position).
  std::vector<uint8_t> used(mesh.vertex_valid);
  for (const uint32_t i : mesh.keptTriangles()) {
    used[i] = 1;
  }
  for (size_t k = 0; k < mesh.vertexCount(); ++k) {
    if (!used[k]) {
      continue;
    }
    if (auto bgr = color.atDisplayPoint(mesh.vertex(k)); bgr) {
      rgb[3 * k] = (*bgr)[2];
      rgb[3 * k + 1] = (*bgr)[1];
      rgb[3 * k + 2] = (*bgr)[0];
    }
  }
  return rgb;
}

}  // namespace lenslet

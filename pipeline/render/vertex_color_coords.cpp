#include "pipeline/render/vertex_color_coords.h"

#include <limits>
#include <stdexcept>

namespace lenslet {

void computeVertexColorCoords(const GridMesh& mesh, const DisplayMapping& map,
                              const ColorProjection& projection, const cv::Mat& occluded,
                              ThreadPool& pool, std::vector<float>& uv) {
  if (!occluded.empty() && (occluded.type() != CV_8UC1 || occluded.cols != mesh.width ||
                            occluded.rows != mesh.height || !occluded.isContinuous())) {
    throw std::invalid_argument(
        "computeVertexColorCoords: the occlusion mask must be CV_8UC1 of the mesh's grid size");
  }
  const size_t n = mesh.vertexCount();
  uv.resize(2 * n);
  const uint8_t* hidden = occluded.empty() ? nullptr : occluded.ptr<uint8_t>(0);
  pool.parallelFor(n, [&](size_t begin, size_t end) {
    constexpr float kNone = std::numeric_limits<float>::quiet_NaN();
    for (size_t k = begin; k < end; ++k) {
      float u = kNone, v = kNone;
      if (hidden == nullptr || hidden[k] == 0) {
        if (auto pixel = projection.colorPixelOf(map.toCamera(mesh.vertex(k))); pixel) {
          u = static_cast<float>(pixel->u);
          v = static_cast<float>(pixel->v);
        }
      }
      uv[2 * k] = u;
      uv[2 * k + 1] = v;
    }
  });
}

}  // namespace lenslet

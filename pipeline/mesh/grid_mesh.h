#pragma once
// The paper's grid triangulation of a depth image: one vertex per depth pixel,
// two triangles per 2 x 2 block, O(n), fixed topology for a depth resolution.

#include <cstdint>
#include <vector>

#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/vec3.h"
#include "pipeline/mesh/mesh_spec.h"
#include "pipeline/optics/display_mapping.h"

namespace lenslet {

struct Aabb {
  Vec3 lo{1e300, 1e300, 1e300};
  Vec3 hi{-1e300, -1e300, -1e300};
  bool empty() const { return lo.x > hi.x; }
  void extend(const Vec3& p);
};

// The topology (every grid triangle) is fixed for a depth resolution, so that
// the ray-tracing structure can be refitted from frame to frame instead of
// rebuilt; which triangles a frame keeps is a per-triangle mask.
struct GridMesh {
  int width = 0;  // depth grid size
  int height = 0;
  // 3 floats per vertex, display frame, mm (+1 pad: Embree reads 16 bytes).
  // A vertex without depth sits on a valid neighbour, so that the triangles
  // it spoils stay small for the acceleration structure.
  std::vector<float> positions;
  std::vector<uint8_t> vertex_valid;   // 1 where the depth pixel gave a vertex
  std::vector<uint32_t> triangles;     // 3 vertex indices per grid triangle (fixed)
  std::vector<uint8_t> triangle_kept;  // 1 per grid triangle: part of this frame's model
  size_t kept_count = 0;
  Aabb bounds;  // of all valid vertices (covers every kept triangle)

  size_t vertexCount() const { return static_cast<size_t>(width) * height; }
  size_t gridTriangleCount() const { return triangles.size() / 3; }
  size_t triangleCount() const { return kept_count; }  // kept triangles
  // The kept triangles' indices (3 per triangle), e.g. for export.
  std::vector<uint32_t> keptTriangles() const;
  Vec3 vertex(size_t i) const {
    return {positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]};
  }
};

// Per-pixel undistorted rays of a depth camera, computed once per camera.
class DepthRayTable {
 public:
  explicit DepthRayTable(const Intrinsics& depth);
  const Vec3& ray(int u, int v) const { return rays_[static_cast<size_t>(v) * width_ + u]; }
  // The ray at a fractional pixel position: bilinear between the table's
  // rays, extrapolated linearly beyond the outer pixel centres.
  Vec3 rayAt(double x, double y) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_;
  std::vector<Vec3> rays_;
};

// Builds the mesh in display space. `mesh` is reused across frames to avoid
// per-frame allocation. With edge_aware, triangles whose depth span exceeds
// spec.edge_depth_ratio * mean depth are dropped as well.
void buildGridMesh(const cv::Mat& depth_mm, const DepthRayTable& rays, const DisplayMapping& map,
                   const MappingSpec& range, bool edge_aware, const MeshSpec& spec, GridMesh& mesh);

}  // namespace lenslet

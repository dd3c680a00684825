#include "pipeline/mesh/grid_mesh.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lenslet {

void Aabb::extend(const Vec3& p) {
  lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
}

DepthRayTable::DepthRayTable(const Intrinsics& depth)
    : width_(depth.width), height_(depth.height) {
  rays_.resize(static_cast<size_t>(width_) * height_);
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      rays_[static_cast<size_t>(v) * width_ + u] = depth.unprojectRay({double(u), double(v)});
    }
  }
}

void buildGridMesh(const cv::Mat& depth_mm, const DepthRayTable& rays, const DisplayMapping& map,
                   const MappingSpec& range, bool edge_aware, const MeshSpec& spec,
                   GridMesh& mesh) {
  if (depth_mm.type() != CV_32FC1 || depth_mm.cols != rays.width() ||
      depth_mm.rows != rays.height()) {
    throw std::invalid_argument("buildGridMesh: depth image does not match the ray table");
  }
  const int w = depth_mm.cols;
  const int h = depth_mm.rows;
  mesh.width = w;
  mesh.height = h;
  const size_t n = static_cast<size_t>(w) * h;
  mesh.positions.resize(3 * n + 1);  // Embree reads 16 bytes for the last vertex
  mesh.positions[3 * n] = 0.0f;
  mesh.vertex_valid.resize(n);
  mesh.triangles.clear();
  mesh.triangles.reserve(6 * n);
  mesh.bounds = Aabb{};

  for (int v = 0; v < h; ++v) {
    const float* row = depth_mm.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      const size_t k = static_cast<size_t>(v) * w + u;
      const double z = row[u];
      const bool valid = z > 0.0 && z >= range.near_mm && z <= range.far_mm;
      mesh.vertex_valid[k] = valid ? 1 : 0;
      const Vec3 p = valid ? map.toDisplay(rays.ray(u, v) * z) : Vec3{};
      mesh.positions[3 * k] = static_cast<float>(p.x);
      mesh.positions[3 * k + 1] = static_cast<float>(p.y);
      mesh.positions[3 * k + 2] = static_cast<float>(p.z);
      if (valid) {
        mesh.bounds.extend(p);  // a superset of what the kept triangles cover
      }
    }
  }

  auto keep = [&](uint32_t a, uint32_t b, uint32_t c) {
    if (!mesh.vertex_valid[a] || !mesh.vertex_valid[b] || !mesh.vertex_valid[c]) {
      return;
    }
    if (edge_aware) {
      const float* d = depth_mm.ptr<float>(0);
      const double za = d[a], zb = d[b], zc = d[c];
      const double span = std::max({za, zb, zc}) - std::min({za, zb, zc});
      if (span > spec.edge_depth_ratio * (za + zb + zc) / 3.0) {
        return;
      }
    }
    mesh.triangles.insert(mesh.triangles.end(), {a, b, c});
  };

  for (int v = 0; v + 1 < h; ++v) {
    for (int u = 0; u + 1 < w; ++u) {
      const uint32_t v1 = static_cast<uint32_t>(v * w + u);  // (u, v)
      const uint32_t v2 = v1 + 1;                             // (u+1, v)
      const uint32_t v4 = v1 + static_cast<uint32_t>(w);      // (u, v+1)
      const uint32_t v3 = v4 + 1;                             // (u+1, v+1)
      keep(v1, v2, v4);
      keep(v2, v3, v4);
    }
  }

}

}  // namespace lenslet

#include "pipeline/mesh/grid_mesh.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lenslet {

void Aabb::extend(const Vec3& p) {
  lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
}

DepthRayTable::DepthRayTable(const Intrinsics& depth) : width_(depth.width), height_(depth.height) {
  rays_.resize(static_cast<size_t>(width_) * height_);
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      rays_[static_cast<size_t>(v) * width_ + u] = depth.unprojectRay({double(u), double(v)});
    }
  }
}

Vec3 DepthRayTable::rayAt(double x, double y) const {
  const int i = std::clamp(static_cast<int>(std::floor(x)), 0, width_ - 2);
  const int j = std::clamp(static_cast<int>(std::floor(y)), 0, height_ - 2);
  const double fx = x - i, fy = y - j;
  const Vec3 top = ray(i, j) * (1.0 - fx) + ray(i + 1, j) * fx;
  const Vec3 bottom = ray(i, j + 1) * (1.0 - fx) + ray(i + 1, j + 1) * fx;
  return top * (1.0 - fy) + bottom * fy;
}

std::vector<uint32_t> GridMesh::keptTriangles() const {
  std::vector<uint32_t> kept;
  kept.reserve(3 * kept_count);
  for (size_t t = 0; t < gridTriangleCount(); ++t) {
    if (triangle_kept[t]) {
      kept.insert(kept.end(), triangles.begin() + static_cast<std::ptrdiff_t>(3 * t),
                  triangles.begin() + static_cast<std::ptrdiff_t>(3 * t + 3));
    }
  }
  return kept;
}

namespace {

// The fixed grid topology: (V1, V2, V4) and (V2, V3, V4) per 2 x 2 block,
// V1 = (u, v), V2 = (u+1, v), V3 = (u+1, v+1), V4 = (u, v+1).
void makeGridTopology(int w, int h, std::vector<uint32_t>& triangles) {
  triangles.clear();
  triangles.reserve(static_cast<size_t>(6) * (w - 1) * (h - 1));
  for (int v = 0; v + 1 < h; ++v) {
    for (int u = 0; u + 1 < w; ++u) {
      const uint32_t v1 = static_cast<uint32_t>(v * w + u);
      const uint32_t v2 = v1 + 1;
      const uint32_t v4 = v1 + static_cast<uint32_t>(w);
      const uint32_t v3 = v4 + 1;
      triangles.insert(triangles.end(), {v1, v2, v4, v2, v3, v4});
    }
  }
}

}  // namespace

void buildGridMesh(const cv::Mat& depth_mm, const DepthRayTable& rays, const DisplayMapping& map,
                   const MappingSpec& range, bool edge_aware, const MeshSpec& spec,
                   GridMesh& mesh) {
  if (depth_mm.type() != CV_32FC1 || !depth_mm.isContinuous() || depth_mm.cols != rays.width() ||
      depth_mm.rows != rays.height() || depth_mm.cols < 2 || depth_mm.rows < 2) {
    throw std::invalid_argument("buildGridMesh: depth image does not match the ray table");
  }
  const int w = depth_mm.cols;
  const int h = depth_mm.rows;
  if (mesh.width != w || mesh.height != h) {
    mesh.width = w;
    mesh.height = h;
    makeGridTopology(w, h, mesh.triangles);
  }
  const size_t n = static_cast<size_t>(w) * h;
  mesh.positions.resize(3 * n + 1);
  mesh.positions[3 * n] = 0.0f;
  mesh.vertex_valid.resize(n);
  mesh.triangle_kept.resize(mesh.gridTriangleCount());
  mesh.bounds = Aabb{};

  // A vertex without depth takes the position of the nearest valid vertex to
  // its left in the row (or the first one to its right), else the anchor.
  const Vec3 fallback = map.toDisplay(map.anchor_mm);
  for (int v = 0; v < h; ++v) {
    const float* row = depth_mm.ptr<float>(v);
    int first_valid = -1;
    Vec3 last{};
    bool have_last = false;
    for (int u = 0; u < w; ++u) {
      const size_t k = static_cast<size_t>(v) * w + u;
      const double z = row[u];
      const bool valid = z > 0.0 && z >= range.near_mm && z <= range.far_mm;
      mesh.vertex_valid[k] = valid ? 1 : 0;
      Vec3 p;
      if (valid) {
        p = map.toDisplay(rays.ray(u, v) * z);
        mesh.bounds.extend(p);
        last = p;
        have_last = true;
        if (first_valid < 0) {
          first_valid = u;
        }
      } else {
        p = have_last ? last : fallback;
      }
      mesh.positions[3 * k] = static_cast<float>(p.x);
      mesh.positions[3 * k + 1] = static_cast<float>(p.y);
      mesh.positions[3 * k + 2] = static_cast<float>(p.z);
    }
    // Leading invalid pixels: move them onto the row's first valid vertex.
    for (int u = 0; first_valid > 0 && u < first_valid; ++u) {
      const size_t k = static_cast<size_t>(v) * w + u;
      const size_t f = static_cast<size_t>(v) * w + first_valid;
      for (int c = 0; c < 3; ++c) {
        mesh.positions[3 * k + c] = mesh.positions[3 * f + c];
      }
    }
  }

  const float* depth = depth_mm.ptr<float>(0);  // continuous, checked above
  size_t kept = 0;
  for (size_t t = 0; t < mesh.gridTriangleCount(); ++t) {
    const uint32_t a = mesh.triangles[3 * t], b = mesh.triangles[3 * t + 1],
                   c = mesh.triangles[3 * t + 2];
    bool keep = mesh.vertex_valid[a] && mesh.vertex_valid[b] && mesh.vertex_valid[c];
    if (keep && edge_aware) {
      const double za = depth[a], zb = depth[b], zc = depth[c];
      const double span = std::max({za, zb, zc}) - std::min({za, zb, zc});
      keep = span <= spec.edge_depth_ratio * (za + zb + zc) / 3.0;
    }
    mesh.triangle_kept[t] = keep ? 1 : 0;
    kept += keep ? 1 : 0;
  }
  mesh.kept_count = kept;
}

}  // namespace lenslet

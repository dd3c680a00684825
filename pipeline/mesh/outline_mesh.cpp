#include "pipeline/mesh/outline_mesh.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/mesh/depth_discontinuity.h"

namespace lenslet {

namespace {

// The six neighbours a vertex shares grid edges with: the four axis ones and
// the cell diagonal (u+1, v) - (u, v+1). The opposite of d is kOpposite[d].
constexpr int kDu[6] = {1, 0, -1, 0, 1, -1};
constexpr int kDv[6] = {0, 1, 0, -1, -1, 1};
constexpr int kOpposite[6] = {2, 3, 0, 1, 5, 4};
constexpr int kAxisNeighbours = 4;

enum : uint8_t { kNone = 0, kValid = 1, kExtension = 2 };

double spacing(const Vec3& a, const Vec3& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

}  // namespace

void buildOutlineMesh(const cv::Mat& depth_mm, const DepthRayTable& rays, const DisplayMapping& map,
                      const MappingSpec& range, const MeshSpec& spec, GridMesh& mesh) {
  // The plain build checks the input, sets the topology, vertex_valid and
  // the positions of every valid vertex; the rest is redone below.
  buildGridMesh(depth_mm, rays, map, range, false, spec, mesh);
  const DepthDiscontinuityRule rule(spec);
  const int w = mesh.width, h = mesh.height;
  const size_t n = mesh.vertexCount();
  const float* depth = depth_mm.ptr<float>(0);
  const auto inside = [&](int u, int v) { return u >= 0 && v >= 0 && u < w && v < h; };
  const auto index = [&](int u, int v) { return static_cast<size_t>(v) * w + u; };

  std::vector<uint8_t> kind(n);
  std::vector<float> z(n, 0.0f);
  for (size_t k = 0; k < n; ++k) {
    kind[k] = mesh.vertex_valid[k] ? kValid : kNone;
    z[k] = mesh.vertex_valid[k] ? depth[k] : 0.0f;
  }
  const auto continuousReadings = [&](size_t a, size_t b, int ua, int va, int ub, int vb) {
    return rule.continuous(z[a], z[b], spacing(rays.ray(ua, va), rays.ray(ub, vb)));
  };

  // Flying pixels: a reading with valid neighbours but none it joins.
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t k = index(u, v);
      if (kind[k] != kValid) {
        continue;
      }
      bool any_valid = false, any_joined = false;
      for (int d = 0; d < 6 && !any_joined; ++d) {
        const int nu = u + kDu[d], nv = v + kDv[d];
        if (inside(nu, nv) && mesh.vertex_valid[index(nu, nv)]) {
          any_valid = true;
          any_joined = continuousReadings(k, index(nu, nv), u, v, nu, nv);
        }
      }
      if (any_valid && !any_joined) {
        kind[k] = kNone;  // stays valid for the point cloud, not for this mesh
      }
    }
  }

  // Extension vertices: halfway toward the nearest surface among the valid
  // axis neighbours (the diagonal ones where there are none), averaged over
  // that surface's neighbours. sources[k] has bit d for each neighbour used.
  std::vector<uint8_t> sources(n, 0);
  std::vector<float> ext_x(n, 0.0f), ext_y(n, 0.0f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t k = index(u, v);
      if (kind[k] != kNone) {
        continue;
      }
      for (int pass = 0; pass < 2; ++pass) {
        const int first = pass == 0 ? 0 : kAxisNeighbours;
        const int last = pass == 0 ? kAxisNeighbours : 6;
        int front = -1;
        for (int d = first; d < last; ++d) {
          const int nu = u + kDu[d], nv = v + kDv[d];
          if (inside(nu, nv) && kind[index(nu, nv)] == kValid &&
              (front < 0 || z[index(nu, nv)] < z[index(u + kDu[front], v + kDv[front])])) {
            front = d;
          }
        }
        if (front < 0) {
          continue;
        }
        const int fu = u + kDu[front], fv = v + kDv[front];
        double sx = 0, sy = 0, sz = 0;
        int count = 0;
        for (int d = first; d < last; ++d) {
          const int nu = u + kDu[d], nv = v + kDv[d];
          if (inside(nu, nv) && kind[index(nu, nv)] == kValid &&
              continuousReadings(index(nu, nv), index(fu, fv), nu, nv, fu, fv)) {
            sources[k] |= static_cast<uint8_t>(1u << d);
            sx += 0.5 * (u + nu);
            sy += 0.5 * (v + nv);
            sz += z[index(nu, nv)];
            ++count;
          }
        }
        kind[k] = kExtension;
        ext_x[k] = static_cast<float>(sx / count);
        ext_y[k] = static_cast<float>(sy / count);
        z[k] = static_cast<float>(sz / count);
        break;
      }
    }
  }

  // Which grid edges join: bit d of joined[k] for the edge to neighbour d.
  std::vector<uint8_t> joined(n, 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t k = index(u, v);
      if (kind[k] == kNone) {
        continue;
      }
      for (const int d : {0, 1, 4}) {
        const int nu = u + kDu[d], nv = v + kDv[d];
        if (!inside(nu, nv)) {
          continue;
        }
        const size_t m = index(nu, nv);
        bool join = false;
        if (kind[m] == kNone) {
          join = false;
        } else if (kind[k] == kValid && kind[m] == kValid) {
          join = continuousReadings(k, m, u, v, nu, nv);
        } else if (kind[k] == kValid) {
          join = (sources[m] >> kOpposite[d]) & 1u;
        } else if (kind[m] == kValid) {
          join = (sources[k] >> d) & 1u;
        } else {
          const Vec3 a = rays.rayAt(ext_x[k], ext_y[k]), b = rays.rayAt(ext_x[m], ext_y[m]);
          join = rule.continuous(z[k], z[m], spacing(a, b));
        }
        if (join) {
          joined[k] |= static_cast<uint8_t>(1u << d);
          joined[m] |= static_cast<uint8_t>(1u << kOpposite[d]);
        }
      }
    }
  }

  // Positions: extension vertices where computed, valid ones pushed half a
  // pixel toward each axis neighbour they are cut from (the image's border
  // included, as a point covers its footprint there too).
  mesh.bounds = Aabb{};
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t k = index(u, v);
      double x = u, y = v;
      if (kind[k] == kNone) {
        continue;  // keeps the plain build's position: no kept triangle uses it
      }
      if (kind[k] == kExtension) {
        x = ext_x[k];
        y = ext_y[k];
      } else if (joined[k] != 0) {
        int px = 0, py = 0;
        for (int d = 0; d < kAxisNeighbours; ++d) {
          if (((joined[k] >> d) & 1u) == 0) {
            px += kDu[d];
            py += kDv[d];
          }
        }
        x += 0.5 * std::clamp(px, -1, 1);
        y += 0.5 * std::clamp(py, -1, 1);
      }
      const Vec3 p = map.toDisplay(rays.rayAt(x, y) * static_cast<double>(z[k]));
      mesh.bounds.extend(p);
      mesh.positions[3 * k] = static_cast<float>(p.x);
      mesh.positions[3 * k + 1] = static_cast<float>(p.y);
      mesh.positions[3 * k + 2] = static_cast<float>(p.z);
    }
  }

  // Triangles: (V1, V2, V4) and (V2, V3, V4) per cell, kept when every edge
  // joins and at least one vertex is a reading.
  size_t kept = 0;
  for (int v = 0; v + 1 < h; ++v) {
    for (int u = 0; u + 1 < w; ++u) {
      const size_t v1 = index(u, v), v2 = v1 + 1, v4 = v1 + static_cast<size_t>(w), v3 = v4 + 1;
      const size_t t = 2 * (static_cast<size_t>(v) * (w - 1) + u);
      const bool first = ((joined[v1] & 0b11u) == 0b11u) && ((joined[v2] >> 5) & 1u) &&
                         (kind[v1] == kValid || kind[v2] == kValid || kind[v4] == kValid);
      const bool second = ((joined[v2] >> 1) & 1u) && (joined[v4] & 1u) &&
                          ((joined[v2] >> 5) & 1u) &&
                          (kind[v2] == kValid || kind[v3] == kValid || kind[v4] == kValid);
      mesh.triangle_kept[t] = first ? 1 : 0;
      mesh.triangle_kept[t + 1] = second ? 1 : 0;
      kept += (first ? 1 : 0) + (second ? 1 : 0);
    }
  }
  mesh.kept_count = kept;
}

}  // namespace lenslet

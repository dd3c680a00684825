#include "sim/world/tessellation.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lenslet::sim {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

class Builder {
 public:
  explicit Builder(LocalMesh& mesh) : m_(mesh) {}

  uint32_t vertex(const Vec3& p, const Vec3& n, double u, double v) {
    const auto index = static_cast<uint32_t>(m_.vertexCount());
    m_.positions.insert(m_.positions.end(), {static_cast<float>(p.x), static_cast<float>(p.y),
                                             static_cast<float>(p.z)});
    m_.normals.insert(m_.normals.end(),
                      {static_cast<float>(n.x), static_cast<float>(n.y), static_cast<float>(n.z)});
    m_.uvs.insert(m_.uvs.end(), {static_cast<float>(u), static_cast<float>(v)});
    return index;
  }

  void triangle(uint32_t a, uint32_t b, uint32_t c, SurfaceKind kind) {
    m_.indices.insert(m_.indices.end(), {a, b, c});
    m_.surfaces.push_back(kind);
  }

  // Quad a b c d (in order around it) as two triangles.
  void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d, SurfaceKind kind) {
    triangle(a, b, c, kind);
    triangle(a, c, d, kind);
  }

 private:
  LocalMesh& m_;
};

// A rectangle centred at c with half-axes U (texture u) and V (texture v).
void rectangle(Builder& b, const Vec3& c, const Vec3& U, const Vec3& V, const Vec3& n) {
  const uint32_t p0 = b.vertex(c - U - V, n, 0, 0);
  const uint32_t p1 = b.vertex(c + U - V, n, 1, 0);
  const uint32_t p2 = b.vertex(c + U + V, n, 1, 1);
  const uint32_t p3 = b.vertex(c - U + V, n, 0, 1);
  b.quad(p0, p1, p2, p3, SurfaceKind::Flat);
}

void plane(Builder& b, const ShapeDesc& s) {
  rectangle(b, {}, {s.width_mm / 2, 0, 0}, {0, s.height_mm / 2, 0}, {0, 0, -1});
}

// Each face shows the texture upright to a viewer outside it whose "down" is
// +y (or, for top and bottom, who faces the box from the -z side).
void box(Builder& b, const ShapeDesc& s) {
  const double hx = s.size_mm.x / 2, hy = s.size_mm.y / 2, hz = s.size_mm.z / 2;
  rectangle(b, {0, 0, -hz}, {hx, 0, 0}, {0, hy, 0}, {0, 0, -1});   // front (faces the camera)
  rectangle(b, {0, 0, hz}, {-hx, 0, 0}, {0, hy, 0}, {0, 0, 1});    // back
  rectangle(b, {-hx, 0, 0}, {0, 0, -hz}, {0, hy, 0}, {-1, 0, 0});  // left
  rectangle(b, {hx, 0, 0}, {0, 0, hz}, {0, hy, 0}, {1, 0, 0});     // right
  rectangle(b, {0, -hy, 0}, {hx, 0, 0}, {0, 0, -hz}, {0, -1, 0});  // top
  rectangle(b, {0, hy, 0}, {hx, 0, 0}, {0, 0, hz}, {0, 1, 0});     // bottom
}

// Longitude phi: x = -sin(phi), z = cos(phi), so that u = 0.5 faces -z and u
// grows to the viewer's right.
Vec3 around(double phi) {
  return {-std::sin(phi), 0, std::cos(phi)};
}

void sphere(Builder& b, const ShapeDesc& s) {
  const int n = s.segments;
  const int m = std::max(4, n / 2);
  const double r = s.radius_mm;
  std::vector<uint32_t> grid(static_cast<size_t>(m + 1) * (n + 1));
  for (int i = 0; i <= m; ++i) {
    const double theta = std::numbers::pi * i / m;  // from the top pole (-y)
    for (int j = 0; j <= n; ++j) {
      const double phi = kTwoPi * j / n;
      const Vec3 a = around(phi);
      const Vec3 normal{std::sin(theta) * a.x, -std::cos(theta), std::sin(theta) * a.z};
      // Pole vertices take the middle of their segment's u, for the fan.
      const double u = (i == 0 || i == m) ? (j + 0.5) / n : static_cast<double>(j) / n;
      grid[static_cast<size_t>(i) * (n + 1) + static_cast<size_t>(j)] =
          b.vertex(normal * r, normal, u, static_cast<double>(i) / m);
    }
  }
  auto at = [&](int i, int j) {
    return grid[static_cast<size_t>(i) * (n + 1) + static_cast<size_t>(j)];
  };
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i == 0) {
        b.triangle(at(i, j), at(i + 1, j + 1), at(i + 1, j), SurfaceKind::Sphere);
      } else if (i == m - 1) {
        b.triangle(at(i, j), at(i, j + 1), at(i + 1, j), SurfaceKind::Sphere);
      } else {
        b.quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j), SurfaceKind::Sphere);
      }
    }
  }
}

void cylinder(Builder& b, const ShapeDesc& s) {
  const int n = s.segments;
  const double r = s.radius_mm, h = s.height_mm / 2;
  std::vector<uint32_t> top(static_cast<size_t>(n + 1)), bottom(static_cast<size_t>(n + 1));
  for (int j = 0; j <= n; ++j) {
    const Vec3 a = around(kTwoPi * j / n);
    top[static_cast<size_t>(j)] =
        b.vertex(a * r + Vec3{0, -h, 0}, a, static_cast<double>(j) / n, 0);
    bottom[static_cast<size_t>(j)] =
        b.vertex(a * r + Vec3{0, h, 0}, a, static_cast<double>(j) / n, 1);
  }
  for (size_t j = 0; j < static_cast<size_t>(n); ++j) {
    b.quad(top[j], top[j + 1], bottom[j + 1], bottom[j], SurfaceKind::CylinderSide);
  }
  for (double y : {-h, h}) {
    const Vec3 normal{0, y < 0 ? -1.0 : 1.0, 0};
    const uint32_t centre = b.vertex({0, y, 0}, normal, 0.5, 0.5);
    std::vector<uint32_t> ring(static_cast<size_t>(n + 1));
    for (int j = 0; j <= n; ++j) {
      const Vec3 a = around(kTwoPi * j / n);
      ring[static_cast<size_t>(j)] =
          b.vertex(a * r + Vec3{0, y, 0}, normal, a.x / 2 + 0.5, a.z / 2 + 0.5);
    }
    for (size_t j = 0; j < static_cast<size_t>(n); ++j) {
      b.triangle(centre, ring[j], ring[j + 1], SurfaceKind::Flat);
    }
  }
}

void torus(Builder& b, const ShapeDesc& s) {
  const int n = s.segments;
  const int m = std::max(12, n / 2);
  const double R = s.major_radius_mm, r = s.minor_radius_mm;
  std::vector<uint32_t> grid(static_cast<size_t>(m + 1) * (n + 1));
  for (int i = 0; i <= m; ++i) {
    const double psi = kTwoPi * i / m;
    for (int j = 0; j <= n; ++j) {
      const double phi = kTwoPi * j / n;
      const Vec3 normal{std::cos(psi) * std::cos(phi), std::cos(psi) * std::sin(phi),
                        std::sin(psi)};
      const Vec3 centre{R * std::cos(phi), R * std::sin(phi), 0};
      // u runs against phi: seen from the side the camera faces (-z), text then
      // reads left to right instead of mirrored.
      grid[static_cast<size_t>(i) * (n + 1) + static_cast<size_t>(j)] =
          b.vertex(centre + normal * r, normal, 1.0 - static_cast<double>(j) / n,
                   static_cast<double>(i) / m);
    }
  }
  auto at = [&](int i, int j) {
    return grid[static_cast<size_t>(i) * (n + 1) + static_cast<size_t>(j)];
  };
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      b.quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j), SurfaceKind::Torus);
    }
  }
}

// Relief in [0, 1] at grid node (i, k).
double relief(const ShapeDesc& s, int i, int k) {
  const double fx = static_cast<double>(i) / s.grid_x, fz = static_cast<double>(k) / s.grid_z;
  if (s.height_map) {
    const cv::Mat& map = *s.height_map;
    const double x = fx * (map.cols - 1), y = fz * (map.rows - 1);
    const int x0 = std::min(static_cast<int>(x), map.cols - 1);
    const int y0 = std::min(static_cast<int>(y), map.rows - 1);
    const int x1 = std::min(x0 + 1, map.cols - 1), y1 = std::min(y0 + 1, map.rows - 1);
    const double wx = x - x0, wy = y - y0;
    const double top = map.at<float>(y0, x0) * (1 - wx) + map.at<float>(y0, x1) * wx;
    const double bottom = map.at<float>(y1, x0) * (1 - wx) + map.at<float>(y1, x1) * wx;
    return top * (1 - wy) + bottom * wy;
  }
  const double x = (fx - 0.5) * s.width_mm, z = (fz - 0.5) * s.depth_mm;
  return 0.5 + 0.25 * std::sin(kTwoPi * x / s.wavelength_x_mm) +
         0.25 * std::cos(kTwoPi * z / s.wavelength_z_mm);
}

void heightfield(Builder& b, const ShapeDesc& s) {
  const int gx = s.grid_x, gz = s.grid_z;
  auto point = [&](int i, int k) {
    return Vec3{(static_cast<double>(i) / gx - 0.5) * s.width_mm, -s.height_mm * relief(s, i, k),
                (static_cast<double>(k) / gz - 0.5) * s.depth_mm};
  };
  std::vector<uint32_t> grid(static_cast<size_t>(gx + 1) * (gz + 1));
  for (int k = 0; k <= gz; ++k) {
    for (int i = 0; i <= gx; ++i) {
      // Central differences (one-sided at the border) for the normal.
      const Vec3 dx = point(std::min(i + 1, gx), k) - point(std::max(i - 1, 0), k);
      const Vec3 dz = point(i, std::min(k + 1, gz)) - point(i, std::max(k - 1, 0));
      const Vec3 normal = normalized(cross(dx, dz));
      grid[static_cast<size_t>(k) * (gx + 1) + static_cast<size_t>(i)] =
          b.vertex(point(i, k), normal, static_cast<double>(i) / gx, static_cast<double>(k) / gz);
    }
  }
  auto at = [&](int i, int k) {
    return grid[static_cast<size_t>(k) * (gx + 1) + static_cast<size_t>(i)];
  };
  for (int k = 0; k < gz; ++k) {
    for (int i = 0; i < gx; ++i) {
      b.quad(at(i, k), at(i + 1, k), at(i + 1, k + 1), at(i, k + 1), SurfaceKind::Smooth);
    }
  }
}

void meshFile(LocalMesh& out, const MeshData& mesh) {
  out.positions = mesh.xyz;
  out.normals.assign(mesh.xyz.size(), 0.0f);
  out.uvs = mesh.uv;
  if (out.uvs.size() != 2 * mesh.vertexCount()) {
    out.uvs.assign(2 * mesh.vertexCount(), 0.0f);
  }
  out.bgr = mesh.bgr;
  out.indices = mesh.triangles;
  out.surfaces.assign(mesh.triangleCount(), SurfaceKind::Flat);
}

}  // namespace

LocalMesh tessellate(const ShapeDesc& shape) {
  LocalMesh mesh;
  Builder b(mesh);
  switch (shape.kind) {
    case ShapeKind::Plane:
      plane(b, shape);
      break;
    case ShapeKind::Box:
      box(b, shape);
      break;
    case ShapeKind::Sphere:
      sphere(b, shape);
      break;
    case ShapeKind::Cylinder:
      cylinder(b, shape);
      break;
    case ShapeKind::Torus:
      torus(b, shape);
      break;
    case ShapeKind::Heightfield:
      heightfield(b, shape);
      break;
    case ShapeKind::Mesh:
      if (shape.mesh) {
        meshFile(mesh, *shape.mesh);
      }
      break;
  }
  return mesh;
}

}  // namespace lenslet::sim

#pragma once
// Triangle meshes of the scene's shapes, in the object's local frame, with
// per-vertex texture coordinates and normals, and per triangle the analytic
// surface it approximates (so that a hit can be refined to the exact surface).

#include <cstdint>
#include <vector>

#include "sim/world/scene_description.h"

namespace lenslet::sim {

enum class SurfaceKind : uint8_t {
  Flat,          // planar facet of the shape itself (plane, box face, cylinder cap, mesh)
  Smooth,        // facet of a smooth surface without closed form (heightfield)
  Sphere,        // |p| = radius
  CylinderSide,  // x^2 + z^2 = radius^2
  Torus,         // (sqrt(x^2 + y^2) - major)^2 + z^2 = minor^2
};

struct LocalMesh {
  std::vector<float> positions;       // 3 per vertex, local mm
  std::vector<float> normals;         // 3 per vertex, local, unit (zero for mesh files)
  std::vector<float> uvs;             // 2 per vertex, texture coordinates (v down)
  std::vector<uint8_t> bgr;           // empty, or 3 per vertex (mesh files with colours)
  std::vector<uint32_t> indices;      // 3 per triangle
  std::vector<SurfaceKind> surfaces;  // 1 per triangle

  size_t vertexCount() const { return positions.size() / 3; }
  size_t triangleCount() const { return indices.size() / 3; }
};

// Spheres use `segments` around the axis and segments / 2 from pole to pole,
// tori `segments` around the ring and max(12, segments / 2) around the tube.
LocalMesh tessellate(const ShapeDesc& shape);

}  // namespace lenslet::sim

#pragma once
// What the polygon EIA needs from a ray tracer: closest hits of 16 rays at a
// time with the grid mesh's kept triangles. Two implementations: RayScene
// (Embree, the reference and fallback) and HeightFieldTracer.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lenslet {

// Sixteen rays in structure-of-arrays form. Only the lanes marked valid need
// to be filled in: a tracer never reads the others.
struct alignas(64) RayPacket16 {
  int32_t valid[16];  // -1 = trace, 0 = skip
  float org_x[16], org_y[16], org_z[16];
  float dir_x[16], dir_y[16], dir_z[16];
  float tnear[16], tfar[16];
};

struct alignas(64) HitPacket16 {
  float t[16];         // +inf where nothing was hit
  uint32_t prim[16];   // grid-triangle index of the mesh
  float u[16], v[16];  // barycentrics: P = (1 - u - v) V0 + u V1 + v V2 (Embree's convention)
};

// All rays of one elemental image: lines through its lens centre c (z = 0)
// and the centres of the lens's panel pixels, as float rays (origin,
// direction, [tnear, tfar]) ready to trace.
struct LensRays {
  double cx = 0, cy = 0;  // lens centre (display frame, mm)
  double gap = 0;         // the panel is the plane z = -gap
  // EIA pixel coordinates (centres at integers) of a panel point (qx, qy):
  // px = px_scale * qx + px_offset, py = py_scale * qy + py_offset.
  double px_scale = 1, px_offset = 0, py_scale = 1, py_offset = 0;
  int x0 = 0, y0 = 0, width = 0, height = 0;  // the lens's pixels
  // One entry per pixel, row-major width x height; lanes with valid == 0
  // are not traced (their other entries are not read).
  std::vector<int32_t> valid;
  std::vector<float> org_x, org_y, org_z, dir_x, dir_y, dir_z, tnear, tfar;
  void resize(int w, int h);
};

struct LensHits {
  std::vector<float> t;  // +inf where nothing was hit
  std::vector<uint32_t> prim;
  std::vector<float> u, v;
  void resize(std::size_t n);
};

class PacketTracer {
 public:
  virtual ~PacketTracer() = default;
  // True when no triangle can be hit.
  virtual bool empty() const = 0;
  // Closest hit with t in [tnear, tfar] of every valid lane.
  // Runs on: any thread, concurrently, once the mesh is set.
  virtual void intersect(const RayPacket16& rays, HitPacket16& hits) const = 0;
  // Closest hits of a whole elemental image's rays (hits resized to its
  // pixels). The default traces them in 4 x 4 packets with intersect().
  // Runs on: any thread, concurrently, once the mesh is set.
  virtual void intersectLens(const LensRays& rays, LensHits& hits) const;
};

}  // namespace lenslet

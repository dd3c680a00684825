#pragma once
// What the polygon EIA needs from a ray tracer: closest hits of 16 rays at a
// time with the grid mesh's kept triangles. Two implementations: RayScene
// (Embree, the reference and fallback) and HeightFieldTracer.

#include <cstdint>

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

class PacketTracer {
 public:
  virtual ~PacketTracer() = default;
  // True when no triangle can be hit.
  virtual bool empty() const = 0;
  // Closest hit with t in [tnear, tfar] of every valid lane.
  // Runs on: any thread, concurrently, once the mesh is set.
  virtual void intersect(const RayPacket16& rays, HitPacket16& hits) const = 0;
};

}  // namespace lenslet

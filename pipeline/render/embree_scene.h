#pragma once
// The one place that talks to Embree 3 (every rtc* call is in
// embree_scene.cpp), so that a move to Embree 4 stays local.

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/render/embree_isa.h"

namespace lenslet {

// Sixteen rays in structure-of-arrays form, as Embree's packets want them.
// Only the lanes marked valid need to be filled in: RayScene never hands the
// others to Embree as they are.
struct alignas(64) RayPacket16 {
  int32_t valid[16];  // -1 = trace, 0 = skip
  float org_x[16], org_y[16], org_z[16];
  float dir_x[16], dir_y[16], dir_z[16];
  float tnear[16], tfar[16];
};

struct alignas(64) HitPacket16 {
  float t[16];         // +inf where nothing was hit
  uint32_t prim[16];   // triangle index in the mesh's kept list
  float u[16], v[16];  // barycentrics of the hit (Embree's convention)
};

// A triangle mesh owned by the caller, for static scenes (the simulator's
// world). positions: 3 floats per vertex plus one padding float at the end
// (Embree reads 16 bytes for the last vertex); indices: 3 per triangle.
struct TriangleMeshView {
  const float* positions = nullptr;
  size_t vertex_count = 0;
  const uint32_t* indices = nullptr;
  size_t triangle_count = 0;
};

// One ray's closest hit with what a shader needs.
struct RayHit {
  float t = std::numeric_limits<float>::infinity();
  uint32_t geometry = 0xFFFFFFFFu;     // index of the mesh in setStaticMeshes
  uint32_t prim = 0;                   // triangle within that mesh
  float u = 0, v = 0;                  // barycentrics (Embree's convention)
  float ng_x = 0, ng_y = 0, ng_z = 0;  // geometric normal, not normalised
  bool hit() const { return geometry != 0xFFFFFFFFu; }
};

// Low and Medium rebuild the structure every frame; Refit builds once and then
// only refits it to the new vertex positions (the grid's topology is fixed),
// with a full rebuild every kRefitsPerRebuild frames so that its quality
// does not drift as the subject moves.
enum class BuildQuality { Low, Medium, Refit };

class RayScene {
 public:
  // threads: the Embree device's thread count ("threads=N"), matched to the
  // render pool so that the two never oversubscribe the cores. isa pins
  // Embree's kernel family ("isa=..."); Auto leaves the choice to Embree.
  // Throws std::runtime_error when the CPU lacks the family asked for or the
  // device cannot be created.
  explicit RayScene(int threads, BuildQuality quality = BuildQuality::Refit,
                    EmbreeIsa isa = EmbreeIsa::Auto);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  static constexpr int kRefitsPerRebuild = 30;

  // Shares (does not copy) the mesh's vertex and index arrays with Embree and
  // refits or rebuilds the acceleration structure. Triangles the mesh does
  // not keep are skipped by an intersection filter. `mesh` must outlive the
  // next tracing calls and stay unchanged until then.
  void setMesh(const GridMesh& mesh);
  bool empty() const { return triangles_ == 0; }
  // True when the last setMesh refitted instead of building from scratch.
  bool lastUpdateWasRefit() const { return last_was_refit_; }

  // Replaces the scene with static meshes (geometry id = index in `meshes`),
  // built once at MEDIUM quality, no filter. The arrays are shared, not
  // copied: they must outlive the tracing calls.
  void setStaticMeshes(std::span<const TriangleMeshView> meshes);

  // Closest hit of one ray with the static meshes (or the grid mesh).
  // Runs on: any thread, concurrently.
  RayHit intersectHit(float ox, float oy, float oz, float dx, float dy, float dz, float tnear,
                      float tfar) const;

  // Runs on: any thread, concurrently, after setMesh. The 16 rays go to
  // Embree in packets of the device's native width (16 on AVX-512, 8 on
  // AVX2 and AVX, 4 on SSE), where Embree honours the valid mask.
  void intersect(const RayPacket16& rays, HitPacket16& hits) const;
  // The packet width intersect() hands to Embree: 16, 8, 4 or 1.
  int nativePacketWidth() const;
  // Single ray; returns the hit distance or +inf.
  float intersect1(float ox, float oy, float oz, float dx, float dy, float dz, float tnear,
                   float tfar, uint32_t* prim = nullptr) const;

  // The device's last error, empty if none.
  std::string lastError() const;

  struct Impl;  // Embree handles; public only so that the C error callback can reach it

 private:
  void releaseGeometries();

  std::unique_ptr<Impl> impl_;
  size_t triangles_ = 0;
  int refits_since_build_ = 0;
  bool last_was_refit_ = false;
};

}  // namespace lenslet

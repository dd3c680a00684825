#include "pipeline/render/embree_scene.h"

#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <embree3/rtcore.h>
#include <fmt/format.h>

namespace lenslet {

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCGeometry geometry = nullptr;
  unsigned geometry_id = RTC_INVALID_GEOMETRY_ID;
  RTCBuildQuality quality = RTC_BUILD_QUALITY_LOW;
  // What the geometry was made for; a change means a new geometry.
  const float* positions = nullptr;
  const uint32_t* indices = nullptr;
  size_t vertices = 0;
  size_t grid_triangles = 0;
  std::vector<RTCGeometry> static_geometries;
  mutable std::mutex error_mutex;
  std::string last_error;
};

namespace {

void onDeviceError(void* user, RTCError code, const char* message) {
  auto* impl = static_cast<RayScene::Impl*>(user);
  std::lock_guard lock(impl->error_mutex);
  impl->last_error = fmt::format("Embree error {}: {}", static_cast<int>(code),
                                 message != nullptr ? message : "(no message)");
}

RTCBuildQuality toEmbree(BuildQuality q) {
  switch (q) {
    case BuildQuality::Low:
      return RTC_BUILD_QUALITY_LOW;
    case BuildQuality::Medium:
      return RTC_BUILD_QUALITY_MEDIUM;
    case BuildQuality::Refit:
      return RTC_BUILD_QUALITY_REFIT;
  }
  return RTC_BUILD_QUALITY_LOW;
}

// Rejects hits on grid triangles that this frame's model does not keep
// (invalid vertex, or cut by the edge-aware rule), so the topology can stay
// fixed. Called by Embree only for candidate hits, which are mostly kept.
void skipDroppedTriangles(const RTCFilterFunctionNArguments* args) {
  const auto* kept = static_cast<const uint8_t*>(args->geometryUserPtr);
  for (unsigned k = 0; k < args->N; ++k) {
    if (args->valid[k] != -1) {
      continue;
    }
    if (kept[RTCHitN_primID(args->hit, args->N, k)] == 0) {
      args->valid[k] = 0;
    }
  }
}

}  // namespace

RayScene::RayScene(int threads, BuildQuality quality) : impl_(std::make_unique<Impl>()) {
  const std::string config = fmt::format("threads={}", threads > 0 ? threads : 1);
  impl_->device = rtcNewDevice(config.c_str());
  if (impl_->device == nullptr) {
    throw std::runtime_error(fmt::format("cannot create an Embree device ({}): error {}", config,
                                         static_cast<int>(rtcGetDeviceError(nullptr))));
  }
  rtcSetDeviceErrorFunction(impl_->device, onDeviceError, impl_.get());
  impl_->quality = toEmbree(quality);
  impl_->scene = rtcNewScene(impl_->device);
  // A LOW-quality scene is two-level, which is what lets the geometry's own
  // quality (LOW rebuild or REFIT) apply. ROBUST: rays through a shared edge
  // of two grid triangles must not slip between them (the grid is regular
  // and the rays coherent, so some would).
  const bool dynamic = quality != BuildQuality::Medium;
  rtcSetSceneBuildQuality(impl_->scene, dynamic ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_MEDIUM);
  rtcSetSceneFlags(impl_->scene, dynamic ? RTC_SCENE_FLAG_DYNAMIC | RTC_SCENE_FLAG_ROBUST
                                         : RTC_SCENE_FLAG_ROBUST);
}

RayScene::~RayScene() {
  releaseGeometries();
  if (impl_->scene != nullptr) {
    rtcReleaseScene(impl_->scene);
  }
  if (impl_->device != nullptr) {
    rtcReleaseDevice(impl_->device);
  }
}

void RayScene::releaseGeometries() {
  Impl& m = *impl_;
  if (m.geometry != nullptr) {
    rtcDetachGeometry(m.scene, m.geometry_id);
    rtcReleaseGeometry(m.geometry);
    m.geometry = nullptr;
  }
  for (size_t k = 0; k < m.static_geometries.size(); ++k) {
    rtcDetachGeometry(m.scene, static_cast<unsigned>(k));
    rtcReleaseGeometry(m.static_geometries[k]);
  }
  m.static_geometries.clear();
}

void RayScene::setStaticMeshes(std::span<const TriangleMeshView> meshes) {
  Impl& m = *impl_;
  releaseGeometries();
  triangles_ = 0;
  for (size_t k = 0; k < meshes.size(); ++k) {
    const TriangleMeshView& mesh = meshes[k];
    RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_MEDIUM);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, mesh.positions,
                               0, 3 * sizeof(float), mesh.vertex_count);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, mesh.indices, 0,
                               3 * sizeof(uint32_t), mesh.triangle_count);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(m.scene, geom, static_cast<unsigned>(k));
    m.static_geometries.push_back(geom);
    triangles_ += mesh.triangle_count;
  }
  // A later setMesh must not take this scene for its own grid.
  m.positions = nullptr;
  rtcCommitScene(m.scene);
  const std::string error = lastError();
  if (!error.empty()) {
    throw std::runtime_error("building the static ray-tracing scene failed: " + error);
  }
}

RayHit RayScene::intersectHit(float ox, float oy, float oz, float dx, float dy, float dz,
                              float tnear, float tfar) const {
  RayHit out;
  if (empty()) {
    return out;
  }
  RTCRayHit rh{};
  rh.ray.org_x = ox;
  rh.ray.org_y = oy;
  rh.ray.org_z = oz;
  rh.ray.dir_x = dx;
  rh.ray.dir_y = dy;
  rh.ray.dir_z = dz;
  rh.ray.tnear = tnear;
  rh.ray.tfar = tfar;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
    return out;
  }
  out.t = rh.ray.tfar;
  out.geometry = rh.hit.geomID;
  out.prim = rh.hit.primID;
  out.u = rh.hit.u;
  out.v = rh.hit.v;
  out.ng_x = rh.hit.Ng_x;
  out.ng_y = rh.hit.Ng_y;
  out.ng_z = rh.hit.Ng_z;
  return out;
}

void RayScene::setMesh(const GridMesh& mesh) {
  Impl& m = *impl_;
  if (!m.static_geometries.empty()) {
    releaseGeometries();
  }
  const bool same_arrays = m.geometry != nullptr && m.positions == mesh.positions.data() &&
                           m.indices == mesh.triangles.data() && m.vertices == mesh.vertexCount() &&
                           m.grid_triangles == mesh.gridTriangleCount();
  const bool refit = same_arrays && m.quality == RTC_BUILD_QUALITY_REFIT &&
                     refits_since_build_ < kRefitsPerRebuild;
  if (!refit && m.geometry != nullptr) {
    rtcDetachGeometry(m.scene, m.geometry_id);
    rtcReleaseGeometry(m.geometry);
    m.geometry = nullptr;
  }
  triangles_ = mesh.triangleCount();
  last_was_refit_ = refit;
  if (refit) {
    ++refits_since_build_;
    rtcUpdateGeometryBuffer(m.geometry, RTC_BUFFER_TYPE_VERTEX, 0);
  } else if (mesh.gridTriangleCount() > 0) {
    refits_since_build_ = 0;
    RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, m.quality);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                               mesh.positions.data(), 0, 3 * sizeof(float), mesh.vertexCount());
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                               mesh.triangles.data(), 0, 3 * sizeof(uint32_t),
                               mesh.gridTriangleCount());
    rtcSetGeometryIntersectFilterFunction(geom, skipDroppedTriangles);
    m.geometry_id = rtcAttachGeometry(m.scene, geom);
    m.geometry = geom;
    m.positions = mesh.positions.data();
    m.indices = mesh.triangles.data();
    m.vertices = mesh.vertexCount();
    m.grid_triangles = mesh.gridTriangleCount();
  }
  if (m.geometry != nullptr) {
    rtcSetGeometryUserData(m.geometry, const_cast<uint8_t*>(mesh.triangle_kept.data()));
    rtcCommitGeometry(m.geometry);
  }
  rtcCommitScene(m.scene);
  const std::string error = lastError();
  if (!error.empty()) {
    throw std::runtime_error("building the ray-tracing scene failed: " + error);
  }
}

void RayScene::intersect(const RayPacket16& rays, HitPacket16& hits) const {
  alignas(64) RTCRayHit16 rh;
  for (int k = 0; k < 16; ++k) {
    rh.ray.org_x[k] = rays.org_x[k];
    rh.ray.org_y[k] = rays.org_y[k];
    rh.ray.org_z[k] = rays.org_z[k];
    rh.ray.dir_x[k] = rays.dir_x[k];
    rh.ray.dir_y[k] = rays.dir_y[k];
    rh.ray.dir_z[k] = rays.dir_z[k];
    rh.ray.tnear[k] = rays.tnear[k];
    rh.ray.tfar[k] = rays.tfar[k];
    rh.ray.time[k] = 0.0f;
    rh.ray.mask[k] = 0xFFFFFFFFu;
    rh.ray.id[k] = static_cast<unsigned>(k);
    rh.ray.flags[k] = 0;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  if (!empty()) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersect16(rays.valid, impl_->scene, &context, &rh);
  }
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int k = 0; k < 16; ++k) {
    const bool hit = rays.valid[k] != 0 && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
    hits.t[k] = hit ? rh.ray.tfar[k] : kInf;
    hits.prim[k] = hit ? rh.hit.primID[k] : 0;
    hits.u[k] = hit ? rh.hit.u[k] : 0.0f;
    hits.v[k] = hit ? rh.hit.v[k] : 0.0f;
  }
}

float RayScene::intersect1(float ox, float oy, float oz, float dx, float dy, float dz, float tnear,
                           float tfar, uint32_t* prim) const {
  const RayHit hit = intersectHit(ox, oy, oz, dx, dy, dz, tnear, tfar);
  if (hit.hit() && prim != nullptr) {
    *prim = hit.prim;
  }
  return hit.t;
}

std::string RayScene::lastError() const {
  std::lock_guard lock(impl_->error_mutex);
  return impl_->last_error;
}

}  // namespace lenslet

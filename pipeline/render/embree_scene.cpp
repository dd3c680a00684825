#include "pipeline/render/embree_scene.h"

#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <utility>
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
  int packet_width = 1;  // the widest packet the device traces natively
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

RayScene::RayScene(int threads, BuildQuality quality, EmbreeIsa isa)
    : impl_(std::make_unique<Impl>()) {
  if (!cpuOffersEmbreeIsa(isa)) {
    std::string offered;
    for (EmbreeIsa o : embreeIsasOfThisCpu()) {
      offered += fmt::format("{}{}", offered.empty() ? "" : ", ", embreeIsaName(o));
    }
    throw std::runtime_error(
        fmt::format("Embree ISA \"{}\" is not offered by this CPU (it offers: {})",
                    embreeIsaName(isa), offered.empty() ? "none of Embree's" : offered));
  }
  std::string config = fmt::format("threads={}", threads > 0 ? threads : 1);
  if (isa != EmbreeIsa::Auto) {
    config += fmt::format(",isa={}", embreeIsaName(isa));
  }
  impl_->device = rtcNewDevice(config.c_str());
  if (impl_->device == nullptr) {
    throw std::runtime_error(fmt::format("cannot create an Embree device ({}): error {}", config,
                                         static_cast<int>(rtcGetDeviceError(nullptr))));
  }
  rtcSetDeviceErrorFunction(impl_->device, onDeviceError, impl_.get());
  // Only a packet of the native width reaches Embree's packet kernels with
  // its valid mask. A wider one is split up by Embree's ray-stream code,
  // which ignores the mask and takes every lane with tnear <= tfar as live.
  for (const auto& [property, width] : {std::pair{RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED, 16},
                                        std::pair{RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED, 8},
                                        std::pair{RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED, 4}}) {
    if (rtcGetDeviceProperty(impl_->device, property) != 0) {
      impl_->packet_width = width;
      break;
    }
  }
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

namespace {

// Copies lanes [first, first + K) of `rays` into an Embree packet of width K
// (RTCRayHit4/8/16). A lane that is switched off gets a well-formed ray with
// tnear > tfar, which every Embree path treats as inactive: its contents are
// never read from the caller's (possibly uninitialised) lane.
template <int K, typename EmbreePacket>
bool loadLanes(const RayPacket16& rays, int first, EmbreePacket& rh, int (&valid)[K]) {
  bool any = false;
  for (int k = 0; k < K; ++k) {
    const int lane = first + k;
    const bool live = rays.valid[lane] != 0;
    valid[k] = live ? -1 : 0;
    any = any || live;
    rh.ray.org_x[k] = live ? rays.org_x[lane] : 0.0f;
    rh.ray.org_y[k] = live ? rays.org_y[lane] : 0.0f;
    rh.ray.org_z[k] = live ? rays.org_z[lane] : 0.0f;
    rh.ray.dir_x[k] = live ? rays.dir_x[lane] : 0.0f;
    rh.ray.dir_y[k] = live ? rays.dir_y[lane] : 0.0f;
    rh.ray.dir_z[k] = live ? rays.dir_z[lane] : 1.0f;
    rh.ray.tnear[k] = live ? rays.tnear[lane] : 1.0f;
    rh.ray.tfar[k] = live ? rays.tfar[lane] : 0.0f;
    rh.ray.time[k] = 0.0f;
    rh.ray.mask[k] = 0xFFFFFFFFu;
    rh.ray.id[k] = static_cast<unsigned>(lane);
    rh.ray.flags[k] = 0;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  return any;
}

template <int K, typename EmbreePacket>
void storeLanes(const EmbreePacket& rh, const int (&valid)[K], int first, HitPacket16& hits) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int k = 0; k < K; ++k) {
    const bool hit = valid[k] != 0 && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
    hits.t[first + k] = hit ? rh.ray.tfar[k] : kInf;
    hits.prim[first + k] = hit ? rh.hit.primID[k] : 0;
    hits.u[first + k] = hit ? rh.hit.u[k] : 0.0f;
    hits.v[first + k] = hit ? rh.hit.v[k] : 0.0f;
  }
}

// Traces the 16 lanes as 16 / K packets of K with `trace` (rtcIntersectK).
template <int K, typename EmbreePacket, typename Trace>
void traceInPackets(const RayPacket16& rays, HitPacket16& hits, RTCScene scene, Trace trace) {
  for (int first = 0; first < 16; first += K) {
    alignas(64) EmbreePacket rh;
    alignas(64) int valid[K];
    if (loadLanes<K>(rays, first, rh, valid)) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      trace(valid, scene, &context, &rh);
    }
    storeLanes<K>(rh, valid, first, hits);
  }
}

}  // namespace

void RayScene::intersect(const RayPacket16& rays, HitPacket16& hits) const {
  if (empty()) {
    for (int k = 0; k < 16; ++k) {
      hits.t[k] = std::numeric_limits<float>::infinity();
      hits.prim[k] = 0;
      hits.u[k] = hits.v[k] = 0.0f;
    }
    return;
  }
  RTCScene scene = impl_->scene;
  switch (impl_->packet_width) {
    case 16:
      traceInPackets<16, RTCRayHit16>(rays, hits, scene, rtcIntersect16);
      break;
    case 8:
      traceInPackets<8, RTCRayHit8>(rays, hits, scene, rtcIntersect8);
      break;
    case 4:
      traceInPackets<4, RTCRayHit4>(rays, hits, scene, rtcIntersect4);
      break;
    default:
      for (int k = 0; k < 16; ++k) {
        const RayHit hit =
            rays.valid[k] == 0
                ? RayHit{}
                : intersectHit(rays.org_x[k], rays.org_y[k], rays.org_z[k], rays.dir_x[k],
                               rays.dir_y[k], rays.dir_z[k], rays.tnear[k], rays.tfar[k]);
        hits.t[k] = hit.t;
        hits.prim[k] = hit.hit() ? hit.prim : 0;
        hits.u[k] = hit.u;
        hits.v[k] = hit.v;
      }
      break;
  }
}

int RayScene::nativePacketWidth() const {
  return impl_->packet_width;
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

#include "pipeline/render/embree_scene.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>

#include <fmt/format.h>

namespace lenslet {

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCGeometry geometry = nullptr;
  unsigned geometry_id = RTC_INVALID_GEOMETRY_ID;
  RTCBuildQuality quality = RTC_BUILD_QUALITY_LOW;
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
    case BuildQuality::High:
      return RTC_BUILD_QUALITY_HIGH;
  }
  return RTC_BUILD_QUALITY_LOW;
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
  rtcSetSceneBuildQuality(impl_->scene, impl_->quality);
  // ROBUST: rays through a shared edge of two grid triangles must not slip
  // between them (the grid is regular and rays are coherent, so they would).
  rtcSetSceneFlags(impl_->scene, quality == BuildQuality::Low
                                     ? RTC_SCENE_FLAG_DYNAMIC | RTC_SCENE_FLAG_ROBUST
                                     : RTC_SCENE_FLAG_ROBUST);
}

RayScene::~RayScene() {
  if (impl_->geometry != nullptr) {
    rtcReleaseGeometry(impl_->geometry);
  }
  if (impl_->scene != nullptr) {
    rtcReleaseScene(impl_->scene);
  }
  if (impl_->device != nullptr) {
    rtcReleaseDevice(impl_->device);
  }
}

void RayScene::setMesh(const GridMesh& mesh) {
  if (impl_->geometry != nullptr) {
    rtcDetachGeometry(impl_->scene, impl_->geometry_id);
    rtcReleaseGeometry(impl_->geometry);
    impl_->geometry = nullptr;
  }
  triangles_ = mesh.triangleCount();
  if (triangles_ > 0) {
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, impl_->quality);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                               mesh.positions.data(), 0, 3 * sizeof(float), mesh.vertexCount());
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                               mesh.triangles.data(), 0, 3 * sizeof(uint32_t), triangles_);
    rtcCommitGeometry(geom);
    impl_->geometry_id = rtcAttachGeometry(impl_->scene, geom);
    impl_->geometry = geom;
  }
  rtcCommitScene(impl_->scene);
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
  constexpr float kInf = std::numeric_limits<float>::infinity();
  if (empty()) {
    return kInf;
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
    return kInf;
  }
  if (prim != nullptr) {
    *prim = rh.hit.primID;
  }
  return rh.ray.tfar;
}

std::string RayScene::lastError() const {
  std::lock_guard lock(impl_->error_mutex);
  return impl_->last_error;
}

}  // namespace lenslet

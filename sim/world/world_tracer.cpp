#include "sim/world/world_tracer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "pipeline/render/embree_scene.h"
#include "sim/world/procedural_texture.h"

namespace lenslet::sim {

namespace {

constexpr int kNewtonIterations = 24;

Vec3 vertexAt(const std::vector<float>& a, uint32_t i) {
  return {a[3 * static_cast<size_t>(i)], a[3 * static_cast<size_t>(i) + 1],
          a[3 * static_cast<size_t>(i) + 2]};
}

// The root of a t^2 + 2 b t + c = 0 (a > 0) nearest to `guess`; nullopt
// without real roots (beyond rounding).
std::optional<double> nearestRoot(double a, double b, double c, double guess) {
  double disc = b * b - a * c;
  if (disc < 0) {
    if (disc < -1e-9 * (b * b + std::abs(a * c))) {
      return std::nullopt;
    }
    disc = 0;
  }
  const double s = std::sqrt(disc);
  const double t1 = (-b - s) / a, t2 = (-b + s) / a;
  return std::abs(t1 - guess) <= std::abs(t2 - guess) ? t1 : t2;
}

struct Refined {
  double t;
  Vec3 local_normal;
};

std::optional<Refined> refineSphere(const Vec3& lo, const Vec3& ld, double r, double guess) {
  const auto t = nearestRoot(dot(ld, ld), dot(lo, ld), dot(lo, lo) - r * r, guess);
  if (!t) {
    return std::nullopt;
  }
  return Refined{*t, normalized(lo + ld * *t)};
}

std::optional<Refined> refineCylinder(const Vec3& lo, const Vec3& ld, double r, double guess) {
  const double a = ld.x * ld.x + ld.z * ld.z;
  if (a < 1e-12) {
    return std::nullopt;
  }
  const auto t =
      nearestRoot(a, lo.x * ld.x + lo.z * ld.z, lo.x * lo.x + lo.z * lo.z - r * r, guess);
  if (!t) {
    return std::nullopt;
  }
  const Vec3 p = lo + ld * *t;
  return Refined{*t, normalized(Vec3{p.x, 0, p.z})};
}

// Newton steps on the torus's signed distance along the ray.
std::optional<Refined> refineTorus(const Vec3& lo, const Vec3& ld, double R, double r,
                                   double guess) {
  double t = guess;
  for (int k = 0; k < kNewtonIterations; ++k) {
    const Vec3 p = lo + ld * t;
    const double rho = std::hypot(p.x, p.y);
    const double qx = rho - R;
    const double q = std::hypot(qx, p.z);
    if (rho < 1e-9 || q < 1e-9) {
      return std::nullopt;
    }
    const Vec3 grad{qx * p.x / (rho * q), qx * p.y / (rho * q), p.z / q};
    const double slope = dot(grad, ld);
    if (std::abs(slope) < 1e-4) {
      return std::nullopt;  // grazing: Newton is unreliable
    }
    const double step = (q - r) / slope;
    t -= step;
    if (std::abs(step) < 1e-10 * (1.0 + std::abs(t))) {
      const Vec3 pe = lo + ld * t;
      const double rhoe = std::hypot(pe.x, pe.y);
      const double qxe = rhoe - R;
      const double qe = std::hypot(qxe, pe.z);
      if (rhoe < 1e-9 || qe < 1e-9) {
        return std::nullopt;
      }
      return Refined{t, Vec3{qxe * pe.x / (rhoe * qe), qxe * pe.y / (rhoe * qe), pe.z / qe}};
    }
  }
  return std::nullopt;
}

// Surfaces are band-limited before anyone samples them: the texture is blurred
// to kTexturePrefilterMm on the object (about one colour-camera pixel at 1 m,
// standing in for the lens's blur). The simulated camera and the ground truth
// then sample the same surface, and what the comparison measures is what the
// capture and the model lose, not two different aliasings of detail finer
// than either can resolve.
constexpr double kTexturePrefilterMm = 1.0;

cv::Mat prefilterTexture(cv::Mat texture, const LocalMesh& mesh) {
  if (texture.empty() || texture.total() <= 1) {
    return texture;
  }
  // Millimetres per texel from the mesh's surface area against its area in
  // texture space.
  double area_mm2 = 0, area_uv = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1],
                   c = mesh.indices[3 * t + 2];
    auto p = [&](uint32_t i) {
      return Vec3{mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]};
    };
    area_mm2 += 0.5 * norm(cross(p(b) - p(a), p(c) - p(a)));
    const double du1 = mesh.uvs[2 * b] - mesh.uvs[2 * a],
                 dv1 = mesh.uvs[2 * b + 1] - mesh.uvs[2 * a + 1];
    const double du2 = mesh.uvs[2 * c] - mesh.uvs[2 * a],
                 dv2 = mesh.uvs[2 * c + 1] - mesh.uvs[2 * a + 1];
    area_uv += 0.5 * std::abs(du1 * dv2 - du2 * dv1);
  }
  if (!(area_mm2 > 0) || !(area_uv > 0)) {
    return texture;
  }
  const double texels = area_uv * static_cast<double>(texture.cols) * texture.rows;
  const double mm_per_texel = std::sqrt(area_mm2 / texels);
  const double sigma = kTexturePrefilterMm / mm_per_texel;
  if (sigma < 0.3) {
    return texture;
  }
  cv::Mat blurred;
  cv::GaussianBlur(texture, blurred, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
  return blurred;
}

}  // namespace

WorldTracer::WorldTracer(const SceneDescription& scene, double t_seconds, int threads)
    : scene_(scene), time_(t_seconds) {
  const int n =
      threads > 0 ? threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  rays_ = std::make_unique<RayScene>(n, BuildQuality::Medium);
  objects_.resize(scene_.objects.size());
  for (size_t k = 0; k < scene_.objects.size(); ++k) {
    const ObjectDesc& desc = scene_.objects[k];
    const LocalMesh local = tessellate(desc.shape);
    Object& obj = objects_[k];
    obj.first_vertex = local_positions_.size() / 3;
    obj.vertex_count = local.vertexCount();
    obj.texture = prefilterTexture(renderTexture(desc.texture), local);
    obj.vertex_colors = desc.texture.kind == TextureKind::VertexColor && !local.bgr.empty();
    if (!obj.vertex_colors && obj.texture.empty()) {
      // VertexColor without colours cannot come from the parser; be safe.
      obj.texture = cv::Mat(1, 1, CV_8UC3, cv::Scalar(200, 200, 200));
    }
    switch (desc.shape.kind) {
      case ShapeKind::Sphere:
      case ShapeKind::Cylinder:
        obj.refine_tolerance_mm = 0.25 * desc.shape.radius_mm + 1.0;
        break;
      case ShapeKind::Torus:
        obj.refine_tolerance_mm = 0.25 * desc.shape.minor_radius_mm + 1.0;
        break;
      default:
        break;
    }
    const auto base = static_cast<uint32_t>(obj.first_vertex);
    local_positions_.insert(local_positions_.end(), local.positions.begin(), local.positions.end());
    local_normals_.insert(local_normals_.end(), local.normals.begin(), local.normals.end());
    uvs_.insert(uvs_.end(), local.uvs.begin(), local.uvs.end());
    if (local.bgr.empty()) {
      bgr_.resize(bgr_.size() + 3 * local.vertexCount(), 0);
    } else {
      bgr_.insert(bgr_.end(), local.bgr.begin(), local.bgr.end());
    }
    for (uint32_t index : local.indices) {
      indices_.push_back(base + index);
    }
    triangle_object_.resize(triangle_object_.size() + local.triangleCount(),
                            static_cast<uint32_t>(k));
    triangle_surface_.insert(triangle_surface_.end(), local.surfaces.begin(), local.surfaces.end());
  }
  positions_.assign(local_positions_.size() + 1, 0.0f);  // + Embree's padding float
  for (size_t k = 0; k < objects_.size(); ++k) {
    placeObject(k);
  }
  rebuild();
}

WorldTracer::~WorldTracer() = default;

void WorldTracer::placeObject(size_t k) {
  Object& obj = objects_[k];
  obj.pose = scene_.objects[k].poseAt(time_);
  obj.bounds = Aabb{};
  for (size_t v = obj.first_vertex; v < obj.first_vertex + obj.vertex_count; ++v) {
    const Vec3 p = obj.pose.apply(vertexAt(local_positions_, static_cast<uint32_t>(v)));
    positions_[3 * v] = static_cast<float>(p.x);
    positions_[3 * v + 1] = static_cast<float>(p.y);
    positions_[3 * v + 2] = static_cast<float>(p.z);
    obj.bounds.extend(p);
  }
}

void WorldTracer::rebuild() {
  bounds_ = Aabb{};
  for (const Object& obj : objects_) {
    if (!obj.bounds.empty()) {
      bounds_.extend(obj.bounds.lo);
      bounds_.extend(obj.bounds.hi);
    }
  }
  TriangleMeshView view;
  view.positions = positions_.data();
  view.vertex_count = positions_.size() / 3;
  view.indices = indices_.data();
  view.triangle_count = indices_.size() / 3;
  rays_->setStaticMeshes(std::span<const TriangleMeshView>(&view, 1));
}

void WorldTracer::setTime(double t_seconds) {
  if (t_seconds == time_) {
    return;
  }
  time_ = t_seconds;
  bool moved = false;
  for (size_t k = 0; k < objects_.size(); ++k) {
    if (scene_.objects[k].motion.moving()) {
      placeObject(k);
      moved = true;
    }
  }
  if (moved) {
    rebuild();
  }
}

Vec3 WorldTracer::subjectCentre() const {
  Aabb box;
  for (size_t k : scene_.subject) {
    const Aabb& b = objects_.at(k).bounds;
    if (!b.empty()) {
      box.extend(b.lo);
      box.extend(b.hi);
    }
  }
  return box.empty() ? Vec3{} : (box.lo + box.hi) * 0.5;
}

SurfaceSample WorldTracer::shade(uint32_t prim, float bu, float bv, float t_hit, const Vec3& o,
                                 const Vec3& d) const {
  const uint32_t object = triangle_object_[prim];
  const Object& obj = objects_[object];
  const ObjectDesc& desc = scene_.objects[object];
  const uint32_t* tri = &indices_[3 * static_cast<size_t>(prim)];
  const double w1 = bu, w2 = bv, w0 = 1.0 - w1 - w2;

  SurfaceSample s;
  s.object = static_cast<int>(object);
  s.t = t_hit;

  // Exact surface for the analytic shapes, in the object's local frame.
  const SurfaceKind kind = triangle_surface_[prim];
  std::optional<Refined> refined;
  if (kind == SurfaceKind::Sphere || kind == SurfaceKind::CylinderSide ||
      kind == SurfaceKind::Torus) {
    const Mat3 rt = obj.pose.rotation.transposed();
    const Vec3 lo = rt * (o - obj.pose.translation_mm);
    const Vec3 ld = rt * d;
    if (kind == SurfaceKind::Sphere) {
      refined = refineSphere(lo, ld, desc.shape.radius_mm, t_hit);
    } else if (kind == SurfaceKind::CylinderSide) {
      refined = refineCylinder(lo, ld, desc.shape.radius_mm, t_hit);
    } else {
      refined = refineTorus(lo, ld, desc.shape.major_radius_mm, desc.shape.minor_radius_mm, t_hit);
    }
    if (refined && std::abs(refined->t - t_hit) > obj.refine_tolerance_mm) {
      refined.reset();
    }
  }
  if (refined) {
    s.t = refined->t;
    s.normal = normalized(obj.pose.rotation * refined->local_normal);
  } else {
    // The facet's plane in double precision.
    const Vec3 p0 = vertexAt(positions_, tri[0]);
    const Vec3 p1 = vertexAt(positions_, tri[1]);
    const Vec3 p2 = vertexAt(positions_, tri[2]);
    const Vec3 n = cross(p1 - p0, p2 - p0);
    const double denom = dot(n, d);
    const double area2 = norm(n);
    if (area2 > 0 && std::abs(denom) > 1e-12 * area2) {
      s.t = dot(p0 - o, n) / denom;
    }
    if (kind == SurfaceKind::Flat || area2 == 0) {
      s.normal = area2 > 0 ? n / area2 : -d;
    } else {
      const Vec3 local = vertexAt(local_normals_, tri[0]) * w0 +
                         vertexAt(local_normals_, tri[1]) * w1 +
                         vertexAt(local_normals_, tri[2]) * w2;
      const double len = norm(local);
      s.normal = len > 0 ? obj.pose.rotation * (local / len) : n / area2;
    }
  }
  if (dot(s.normal, d) > 0) {
    s.normal = -s.normal;
  }
  s.point_mm = o + d * s.t;

  if (obj.vertex_colors) {
    for (int c = 0; c < 3; ++c) {
      const double value = bgr_[3 * static_cast<size_t>(tri[0]) + static_cast<size_t>(c)] * w0 +
                           bgr_[3 * static_cast<size_t>(tri[1]) + static_cast<size_t>(c)] * w1 +
                           bgr_[3 * static_cast<size_t>(tri[2]) + static_cast<size_t>(c)] * w2;
      s.color[c] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  } else {
    const auto uv = [&](uint32_t i, int axis) {
      return static_cast<double>(uvs_[2 * static_cast<size_t>(i) + static_cast<size_t>(axis)]);
    };
    const double u = uv(tri[0], 0) * w0 + uv(tri[1], 0) * w1 + uv(tri[2], 0) * w2;
    const double v = uv(tri[0], 1) * w0 + uv(tri[1], 1) * w1 + uv(tri[2], 1) * w2;
    s.color = sampleTexture(obj.texture, u, v);
  }
  return s;
}

std::optional<SurfaceSample> WorldTracer::trace(const Vec3& o, const Vec3& d, double tnear,
                                                double tfar) const {
  const RayHit hit =
      rays_->intersectHit(static_cast<float>(o.x), static_cast<float>(o.y), static_cast<float>(o.z),
                          static_cast<float>(d.x), static_cast<float>(d.y), static_cast<float>(d.z),
                          static_cast<float>(tnear), static_cast<float>(tfar));
  if (!hit.hit()) {
    return std::nullopt;
  }
  return shade(hit.prim, hit.u, hit.v, hit.t, o, d);
}

void WorldTracer::traceMany(std::span<const WorldRay> rays,
                            std::span<std::optional<SurfaceSample>> out) const {
  if (out.size() != rays.size()) {
    throw std::invalid_argument("WorldTracer::traceMany: output and ray counts differ");
  }
  constexpr float kInf = std::numeric_limits<float>::infinity();
  RayPacket16 packet;
  HitPacket16 hits;
  for (size_t begin = 0; begin < rays.size(); begin += 16) {
    const size_t count = std::min<size_t>(16, rays.size() - begin);
    for (size_t k = 0; k < 16; ++k) {
      packet.valid[k] = 0;
      if (k >= count) {
        continue;
      }
      const WorldRay& r = rays[begin + k];
      packet.valid[k] = r.tfar >= r.tnear ? -1 : 0;
      packet.org_x[k] = static_cast<float>(r.origin_mm.x);
      packet.org_y[k] = static_cast<float>(r.origin_mm.y);
      packet.org_z[k] = static_cast<float>(r.origin_mm.z);
      packet.dir_x[k] = static_cast<float>(r.dir.x);
      packet.dir_y[k] = static_cast<float>(r.dir.y);
      packet.dir_z[k] = static_cast<float>(r.dir.z);
      packet.tnear[k] = static_cast<float>(r.tnear);
      packet.tfar[k] = static_cast<float>(r.tfar);
    }
    rays_->intersect(packet, hits);
    for (size_t k = 0; k < count; ++k) {
      const WorldRay& r = rays[begin + k];
      if (packet.valid[k] == 0 || !(hits.t[k] < kInf)) {
        out[begin + k].reset();
        continue;
      }
      out[begin + k] = shade(hits.prim[k], hits.u[k], hits.v[k], hits.t[k], r.origin_mm, r.dir);
    }
  }
}

}  // namespace lenslet::sim

#include "pipeline/render/polygon_eia_renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lenslet {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Slab test of the line o + t d against a box, for t in [t0, t1]; on success
// [t0, t1] is narrowed to the part inside the box.
bool lineHitsBox(const Vec3& o, const Vec3& d, const Aabb& box, double& t0, double& t1) {
  const double os[3] = {o.x, o.y, o.z};
  const double ds[3] = {d.x, d.y, d.z};
  const double lo[3] = {box.lo.x, box.lo.y, box.lo.z};
  const double hi[3] = {box.hi.x, box.hi.y, box.hi.z};
  for (int a = 0; a < 3; ++a) {
    if (std::abs(ds[a]) < 1e-12) {
      if (os[a] < lo[a] || os[a] > hi[a]) {
        return false;
      }
      continue;
    }
    double ta = (lo[a] - os[a]) / ds[a];
    double tb = (hi[a] - os[a]) / ds[a];
    if (ta > tb) {
      std::swap(ta, tb);
    }
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) {
      return false;
    }
  }
  return true;
}

}  // namespace

PolygonEiaRenderer::PolygonEiaRenderer(const DisplayGeometry& display, const RenderSpec& spec)
    : display_(display), spec_(spec) {}

EiaRenderStats PolygonEiaRenderer::trace(const PacketTracer& scene, const GridMesh& mesh,
                                         ThreadPool& pool) {
  hits_.resize(static_cast<size_t>(display_.eiaWidth()) * display_.eiaHeight());
  const size_t lenses = static_cast<size_t>(display_.lensesX()) * display_.lensesY();
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  std::atomic<size_t> rays{0}, hits{0};
  pool.parallelFor(lenses, [&](size_t begin, size_t end) {
    EiaRenderStats local;
    for (size_t k = begin; k < end; ++k) {
      traceLens(LensIndex{static_cast<int>(k % display_.lensesX()),
                          static_cast<int>(k / display_.lensesX())},
                scene, mesh.bounds, local);
    }
    rays += local.rays_traced;
    hits += local.hits;
  });
  EiaRenderStats stats;
  stats.rays_traced = rays.load();
  stats.hits = hits.load();
  stats.trace_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return stats;
}

EiaRenderStats PolygonEiaRenderer::render(const PacketTracer& scene, const GridMesh& mesh,
                                          const ColorSampler& color, ThreadPool& pool,
                                          cv::Mat& eia) {
  if (eia.type() != CV_8UC3 || eia.cols != display_.eiaWidth() ||
      eia.rows != display_.eiaHeight()) {
    throw std::invalid_argument("PolygonEiaRenderer: EIA buffer has the wrong size or type");
  }
  EiaRenderStats stats = trace(scene, mesh, pool);
  const size_t lenses = static_cast<size_t>(display_.lensesX()) * display_.lensesY();
  using Clock = std::chrono::steady_clock;
  const auto t1 = Clock::now();
  // Pixels outside every cell stay black; the shading pass fills the rest.
  eia.setTo(cv::Scalar(0, 0, 0));
  pool.parallelFor(lenses, [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) {
      shadeLens(LensIndex{static_cast<int>(k % display_.lensesX()),
                          static_cast<int>(k / display_.lensesX())},
                mesh, color, eia);
    }
  });
  stats.shade_ms = std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
  return stats;
}

void PolygonEiaRenderer::traceLens(LensIndex lens, const PacketTracer& scene, const Aabb& bounds,
                                   EiaRenderStats& stats) {
  const PixelSpan cols = display_.columnSpan(lens.i);
  const PixelSpan rows = display_.rowSpan(lens.j);
  const Vec3 c = display_.lensCenter(lens);
  const bool orthoscopic = spec_.pickup == Pickup::Orthoscopic;
  const bool have_scene = !scene.empty() && !bounds.empty();
  // Orthoscopic rays start in front of the model's front-most point.
  const double front_z = bounds.hi.z + 1.0;
  const int width = display_.eiaWidth();

  // A whole lens is skipped when none of its rays can reach the model's box:
  // at height z its rays are within c + z (c - q) / g for its pixels q, so
  // over the box's depth range they stay inside an interval per axis.
  if (have_scene) {
    const double g = display_.gap();
    const Vec3 q_first = display_.pixelCenter({cols.begin, rows.begin});
    const Vec3 q_last = display_.pixelCenter({cols.end - 1, rows.end - 1});
    auto reaches = [&](double centre, double q0, double q1, double lo, double hi) {
      const double a0 = (centre - q0) / g, a1 = (centre - q1) / g;
      const double e[4] = {bounds.lo.z * a0, bounds.lo.z * a1, bounds.hi.z * a0, bounds.hi.z * a1};
      constexpr double kSlackMm = 1.0;
      return centre + std::min({e[0], e[1], e[2], e[3]}) <= hi + kSlackMm &&
             centre + std::max({e[0], e[1], e[2], e[3]}) >= lo - kSlackMm;
    };
    if (!reaches(c.x, q_first.x, q_last.x, bounds.lo.x, bounds.hi.x) ||
        !reaches(c.y, q_first.y, q_last.y, bounds.lo.y, bounds.hi.y)) {
      for (int y = rows.begin; y < rows.end; ++y) {
        for (int x = cols.begin; x < cols.end; ++x) {
          hits_[static_cast<size_t>(y) * width + x] = PixelHit{};
        }
      }
      return;
    }
  }
  // Reused by each pool thread from lens to lens.
  thread_local LensRays rays;
  thread_local LensHits found;
  rays.cx = c.x;
  rays.cy = c.y;
  rays.gap = display_.gap();
  rays.px_scale = 1.0 / display_.pixelPitch();
  rays.px_offset = display_.pixelCoordX(0.0);
  rays.py_scale = -1.0 / display_.pixelPitch();
  rays.py_offset = display_.pixelCoordY(0.0);
  rays.x0 = cols.begin;
  rays.y0 = rows.begin;
  rays.resize(cols.size(), rows.size());
  size_t active = 0;
  for (int y = rows.begin; y < rows.end; ++y) {
    for (int x = cols.begin; x < cols.end; ++x) {
      hits_[static_cast<size_t>(y) * width + x] = PixelHit{};
      if (!have_scene) {
        continue;
      }
      const size_t i = static_cast<size_t>(y - rows.begin) * static_cast<size_t>(cols.size()) +
                       static_cast<size_t>(x - cols.begin);
      const Vec3 q = display_.pixelCenter({x, y});
      const Vec3 d = normalized(c - q);
      Vec3 o;
      Vec3 dir;
      if (orthoscopic) {
        // L(t) = c + t d; start where z = front_z and trace back along -d,
        // so the first hit is the surface nearest the viewer.
        o = c + d * (front_z / d.z);
        dir = -d;
      } else {
        o = c;
        dir = d;
      }
      // Rays that cannot reach the model's bounds are not traced at all.
      double t_in = 0.0, t_out = 1e30;
      if (!lineHitsBox(o, dir, bounds, t_in, t_out)) {
        continue;
      }
      rays.valid[i] = -1;
      rays.org_x[i] = static_cast<float>(o.x);
      rays.org_y[i] = static_cast<float>(o.y);
      rays.org_z[i] = static_cast<float>(o.z);
      rays.dir_x[i] = static_cast<float>(dir.x);
      rays.dir_y[i] = static_cast<float>(dir.y);
      rays.dir_z[i] = static_cast<float>(dir.z);
      // Only the stretch inside the model's box can hit (1 mm of slack
      // for float rounding); a short segment lets Embree cull more nodes.
      rays.tnear[i] = static_cast<float>(std::max(0.0, t_in - 1.0));
      rays.tfar[i] = static_cast<float>(t_out + 1.0);
      ++active;
    }
  }
  if (active == 0) {
    return;
  }
  stats.rays_traced += active;
  scene.intersectLens(rays, found);
  for (int y = rows.begin; y < rows.end; ++y) {
    for (int x = cols.begin; x < cols.end; ++x) {
      const size_t i = static_cast<size_t>(y - rows.begin) * static_cast<size_t>(cols.size()) +
                       static_cast<size_t>(x - cols.begin);
      if (rays.valid[i] == 0 || !(found.t[i] < kInf)) {
        continue;
      }
      ++stats.hits;
      hits_[static_cast<size_t>(y) * width + x] = PixelHit{found.prim[i], found.u[i], found.v[i]};
    }
  }
}

void PolygonEiaRenderer::shadeLens(LensIndex lens, const GridMesh& mesh, const ColorSampler& color,
                                   cv::Mat& eia) const {
  const PixelSpan cols = display_.columnSpan(lens.i);
  const PixelSpan rows = display_.rowSpan(lens.j);
  const cv::Vec3b background(spec_.background_rgb[2], spec_.background_rgb[1],
                             spec_.background_rgb[0]);
  const int width = display_.eiaWidth();
  for (int y = rows.begin; y < rows.end; ++y) {
    cv::Vec3b* dst = eia.ptr<cv::Vec3b>(y);
    for (int x = cols.begin; x < cols.end; ++x) {
      const PixelHit& h = hits_[static_cast<size_t>(y) * width + x];
      dst[x] = background;
      if (h.prim == PixelHit::kNoHit) {
        continue;
      }
      // The hit point from its barycentrics on the kept triangle.
      const uint32_t* tri = &mesh.triangles[3 * static_cast<size_t>(h.prim)];
      const Vec3 p = mesh.vertex(tri[0]) * (1.0 - h.u - h.v) + mesh.vertex(tri[1]) * h.u +
                     mesh.vertex(tri[2]) * h.v;
      if (auto bgr = color.atDisplayPoint(p); bgr) {
        dst[x] = cv::Vec3b((*bgr)[0], (*bgr)[1], (*bgr)[2]);
      }
    }
  }
}

}  // namespace lenslet

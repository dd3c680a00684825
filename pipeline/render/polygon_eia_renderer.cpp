#include "pipeline/render/polygon_eia_renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pipeline/render/hit_shading.h"

namespace lenslet {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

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
                                          const HitColorSource& color, ThreadPool& pool,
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
  const cv::Vec3b background(spec_.background_rgb[2], spec_.background_rgb[1],
                             spec_.background_rgb[0]);
  pool.parallelFor(lenses, [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) {
      shadeLensHits(display_,
                    LensIndex{static_cast<int>(k % display_.lensesX()),
                              static_cast<int>(k / display_.lensesX())},
                    hits_, mesh, color, background, eia);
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
  // The pixel centres, lens centre and directions as pixelCenter() and
  // normalized() compute them (the same bits), inline and without branches
  // but the rare axis-parallel ray, since this runs for every pixel.
  const double pitch = display_.pixelPitch();
  const double half_w = display_.eiaWidth() * 0.5, half_h = display_.eiaHeight() * 0.5;
  const double gap = display_.gap();
  const double box_lo[3] = {bounds.lo.x, bounds.lo.y, bounds.lo.z};
  const double box_hi[3] = {bounds.hi.x, bounds.hi.y, bounds.hi.z};
  for (int y = rows.begin; y < rows.end; ++y) {
    for (int x = cols.begin; x < cols.end; ++x) {
      hits_[static_cast<size_t>(y) * width + x] = PixelHit{};
    }
    if (!have_scene) {
      continue;
    }
    const double ay = c.y - (half_h - y - 0.5) * pitch;
    const size_t row = static_cast<size_t>(y - rows.begin) * static_cast<size_t>(cols.size());
    for (int x = cols.begin; x < cols.end; ++x) {
      const size_t i = row + static_cast<size_t>(x - cols.begin);
      const double ax = c.x - (x + 0.5 - half_w) * pitch;
      const double n = std::sqrt(ax * ax + ay * ay + gap * gap);
      const double d[3] = {ax / n, ay / n, gap / n};
      double o[3], dir[3];
      if (orthoscopic) {
        // L(t) = c + t d; start where z = front_z and trace back along -d,
        // so the first hit is the surface nearest the viewer.
        const double s = front_z / d[2];
        o[0] = c.x + d[0] * s;
        o[1] = c.y + d[1] * s;
        o[2] = c.z + d[2] * s;
        dir[0] = -d[0];
        dir[1] = -d[1];
        dir[2] = -d[2];
      } else {
        o[0] = c.x;
        o[1] = c.y;
        o[2] = c.z;
        dir[0] = d[0];
        dir[1] = d[1];
        dir[2] = d[2];
      }
      // Rays that cannot reach the model's bounds are not traced at all.
      double t_in = 0.0, t_out = 1e30;
      bool inside = true;
      for (int k = 0; k < 3; ++k) {
        if (std::abs(dir[k]) < 1e-12) {
          inside = inside && o[k] >= box_lo[k] && o[k] <= box_hi[k];
          continue;
        }
        const double inv = 1.0 / dir[k];
        const double ta = (box_lo[k] - o[k]) * inv, tb = (box_hi[k] - o[k]) * inv;
        t_in = std::max(t_in, std::min(ta, tb));
        t_out = std::min(t_out, std::max(ta, tb));
      }
      if (!inside || t_in > t_out) {
        continue;
      }
      rays.valid[i] = -1;
      rays.org_x[i] = static_cast<float>(o[0]);
      rays.org_y[i] = static_cast<float>(o[1]);
      rays.org_z[i] = static_cast<float>(o[2]);
      rays.dir_x[i] = static_cast<float>(dir[0]);
      rays.dir_y[i] = static_cast<float>(dir[1]);
      rays.dir_z[i] = static_cast<float>(dir[2]);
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

}  // namespace lenslet

#include "pipeline/render/polygon_eia_renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pipeline/render/hit_shading.h"
#include "pipeline/render/lens_rays.h"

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
  const int width = display_.eiaWidth();
  for (int y = rows.begin; y < rows.end; ++y) {
    for (int x = cols.begin; x < cols.end; ++x) {
      hits_[static_cast<size_t>(y) * width + x] = PixelHit{};
    }
  }
  if (scene.empty() || bounds.empty()) {
    return;
  }
  // Reused by each pool thread from lens to lens.
  thread_local LensRays rays;
  thread_local LensHits found;
  // Rays that cannot reach the model's bounds are not traced at all.
  const size_t active = makeLensRays(display_, lens, spec_.pickup, bounds, rays);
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

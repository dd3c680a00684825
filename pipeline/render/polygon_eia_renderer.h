#pragma once
// Ray-traces the EIA of a polygon model: one ray per panel pixel through its
// lens centre (docs/spec/optics.md §4), traced in packets of 4 x 4
// pixels, with elemental images as the tiles of the thread pool.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/render/embree_scene.h"
#include "pipeline/render/packet_tracer.h"
#include "pipeline/render/render_spec.h"
#include "pipeline/render/thread_pool.h"

namespace lenslet {

struct HitColorSource;  // hit_shading.h

struct EiaRenderStats {
  size_t rays_traced = 0;  // rays handed to Embree (others missed the model's bounds)
  size_t hits = 0;
  double trace_ms = 0;  // ray pass
  double shade_ms = 0;  // colour lookup of the hits
};

// What the ray pass found for one EIA pixel.
struct PixelHit {
  uint32_t prim = kNoHit;  // grid-triangle index
  float u = 0, v = 0;      // barycentrics
  static constexpr uint32_t kNoHit = 0xFFFFFFFFu;
};

class PolygonEiaRenderer {
 public:
  PolygonEiaRenderer(const DisplayGeometry& display, const RenderSpec& spec);

  // Renders into `eia` (CV_8UC3 BGR, eiaHeight x eiaWidth; may be a view into
  // a panel-sized buffer). `scene` (Embree or the height-field tracer) must
  // hold `mesh`.
  // Runs on: the calling thread plus the pool's workers.
  // Two passes over the elemental images: rays first (hits into a buffer
  // kept across frames), then shading, so that each can be timed and tuned.
  // Shading: hit_shading.h, from the mesh's per-vertex colour coordinates.
  EiaRenderStats render(const PacketTracer& scene, const GridMesh& mesh,
                        const HitColorSource& color, ThreadPool& pool, cv::Mat& eia);
  // The ray pass alone (hits(), no shading), e.g. to compare tracers.
  EiaRenderStats trace(const PacketTracer& scene, const GridMesh& mesh, ThreadPool& pool);
  // What the last ray pass found, eiaWidth x eiaHeight, row-major.
  const std::vector<PixelHit>& hits() const { return hits_; }

 private:
  void traceLens(LensIndex lens, const PacketTracer& scene, const Aabb& bounds,
                 EiaRenderStats& stats);

  const DisplayGeometry& display_;
  RenderSpec spec_;
  std::vector<PixelHit> hits_;  // eiaWidth x eiaHeight, row-major
};

}  // namespace lenslet

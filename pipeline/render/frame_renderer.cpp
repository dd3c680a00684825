#include "pipeline/render/frame_renderer.h"

#include <chrono>

#include "pipeline/mesh/outline_mesh.h"
#include "pipeline/render/color_sampler.h"
#include "pipeline/render/hit_shading.h"
#include "pipeline/render/vertex_color_coords.h"

namespace lenslet {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

bool sameIntrinsics(const Intrinsics& a, const Intrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion;
}

}  // namespace

FrameRenderer::FrameRenderer(const DisplaySpec& display, const MappingSpec& mapping,
                             const MeshSpec& mesh, const RenderSpec& render, ThreadPool& pool,
                             BuildQuality build)
    : display_(display),
      mapping_spec_(mapping),
      mesh_spec_(mesh),
      render_spec_(render),
      pool_(pool),
      scene_(render.tracer == Tracer::Embree
                 ? std::make_unique<RayScene>(pool.threadCount(), build, render.embree_isa)
                 : nullptr),
      height_(TracerLoops::Auto),
      polygon_(display_, render),
      points_(display_, render) {}

FrameResult FrameRenderer::render(const RgbdFrame& frame, ModelMethod method,
                                  double central_depth_mm, cv::Mat& eia,
                                  const std::optional<DisplayMapping>& previous) {
  const auto start = Clock::now();
  FrameResult result;
  eia.create(display_.eiaHeight(), display_.eiaWidth(), CV_8UC3);

  if (!rays_ || !sameIntrinsics(rays_for_, frame.camera.depth)) {
    rays_ = std::make_unique<DepthRayTable>(frame.camera.depth);
    rays_for_ = frame.camera.depth;
  }

  auto t = Clock::now();
  const auto stats = measureSubject(frame.depth_mm, *rays_, mapping_spec_);
  result.had_depth = stats.has_value();
  result.mapping = computeMapping(mapping_spec_, display_, stats, frame.camera.depth.fx,
                                  central_depth_mm, previous);
  result.timings.mapping_ms = msSince(t);

  t = Clock::now();
  if (method == ModelMethod::PolygonOutline) {
    buildOutlineMesh(frame.depth_mm, *rays_, result.mapping, mapping_spec_, mesh_spec_, mesh_);
  } else {
    buildGridMesh(frame.depth_mm, *rays_, result.mapping, mapping_spec_,
                  method == ModelMethod::PolygonEdge, mesh_spec_, mesh_);
  }
  result.timings.mesh_ms = msSince(t);
  const ColorSampler color(frame.camera, frame.color, result.mapping);

  if (method == ModelMethod::Points) {
    t = Clock::now();
    buildPointCloud(mesh_, color, cloud_);
    result.points = cloud_.positions.size();
    result.timings.mesh_ms += msSince(t);
    t = Clock::now();
    points_.render(cloud_, pool_, eia);
    result.timings.points_ms = msSince(t);
  } else {
    result.triangles = mesh_.triangleCount();
    // Each vertex's colour pixel, once per frame (part of the mesh stage):
    // the finer colour image where the frame has one.
    t = Clock::now();
    const bool fine = !frame.fine_color.empty() && frame.fine_color_projection != nullptr;
    const PinholeColorProjection pinhole(frame.camera);
    computeVertexColorCoords(
        mesh_, result.mapping,
        fine ? *frame.fine_color_projection : static_cast<const ColorProjection&>(pinhole),
        fine ? frame.fine_color_occluded : cv::Mat(), pool_, vertex_color_uv_);
    const HitColorSource hit_color{fine ? frame.fine_color : frame.color, vertex_color_uv_};
    result.timings.mesh_ms += msSince(t);
    t = Clock::now();
    const PacketTracer* tracer = &height_;
    if (scene_) {
      scene_->setMesh(mesh_);
      tracer = scene_.get();
    } else {
      height_.setMesh(mesh_, &pool_);
    }
    result.timings.build_ms = msSince(t);
    result.render = polygon_.render(*tracer, mesh_, hit_color, pool_, eia);
    result.timings.trace_ms = result.render.trace_ms;
    result.timings.shade_ms = result.render.shade_ms;
  }
  result.timings.total_ms = msSince(start);
  return result;
}

}  // namespace lenslet

#pragma once
// One RGB-D frame to one EIA: mapping, model (mesh or points), acceleration
// structure, rays and shading. Holds everything that lives across frames (ray
// table, tracer, buffers) so that a video stream allocates nothing per frame
// once warm.

#include <memory>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/mesh/mesh_spec.h"
#include "pipeline/mesh/point_cloud.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/optics/display_mapping.h"
#include "pipeline/optics/mapping_spec.h"
#include "pipeline/render/embree_scene.h"
#include "pipeline/render/height_field_tracer.h"
#include "pipeline/render/point_cloud_eia.h"
#include "pipeline/render/polygon_eia_renderer.h"
#include "pipeline/render/render_spec.h"
#include "pipeline/render/thread_pool.h"

namespace lenslet {

struct FrameTimings {
  double mapping_ms = 0;  // subject statistics and the camera-to-display map
  double mesh_ms = 0;     // grid triangulation (or point list), vertices' colour pixels
  double build_ms = 0;    // acceleration structure
  double trace_ms = 0;    // ray pass
  double shade_ms = 0;    // colour lookup
  double points_ms = 0;   // point-cloud EIA (points method)
  double total_ms = 0;
};

struct FrameResult {
  DisplayMapping mapping;
  size_t triangles = 0;
  size_t points = 0;
  EiaRenderStats render;
  FrameTimings timings;
  bool had_depth = false;  // false: no valid depth in the working range
};

class FrameRenderer {
 public:
  // With Tracer::Embree, the pool's thread count also sets the Embree
  // device's, so the two never compete for cores. With Tracer::HeightField
  // no Embree device is made at all (it would start a TBB worker thread),
  // so the pool's threads are the only ones the renderer has.
  FrameRenderer(const DisplaySpec& display, const MappingSpec& mapping, const MeshSpec& mesh,
                const RenderSpec& render, ThreadPool& pool,
                BuildQuality build = BuildQuality::Refit);

  const DisplayGeometry& display() const { return display_; }

  // Renders `frame` into `eia` (resized to the EIA if needed). `previous`
  // enables temporal smoothing of the mapping (live video).
  FrameResult render(const RgbdFrame& frame, ModelMethod method, double central_depth_mm,
                     cv::Mat& eia, const std::optional<DisplayMapping>& previous = std::nullopt);

  // The model of the last rendered frame (display frame, mm).
  const GridMesh& mesh() const { return mesh_; }
  const PointCloud& points() const { return cloud_; }
  // The ray pass's hits of the last polygon frame.
  const std::vector<PixelHit>& hits() const { return polygon_.hits(); }
  Tracer tracer() const { return render_spec_.tracer; }
  // Whether this renderer made an Embree device and scene (Tracer::Embree
  // only).
  bool hasEmbreeScene() const { return scene_ != nullptr; }

 private:
  DisplayGeometry display_;
  MappingSpec mapping_spec_;
  MeshSpec mesh_spec_;
  RenderSpec render_spec_;
  ThreadPool& pool_;
  std::unique_ptr<RayScene> scene_;  // Embree: Tracer::Embree only
  HeightFieldTracer height_;         // Tracer::HeightField
  PolygonEiaRenderer polygon_;
  PointCloudEiaRenderer points_;
  std::unique_ptr<DepthRayTable> rays_;
  Intrinsics rays_for_;  // the depth camera the ray table was made for
  GridMesh mesh_;
  std::vector<float> vertex_color_uv_;  // per mesh vertex (vertex_color_coords.h)
  PointCloud cloud_;
};

}  // namespace lenslet

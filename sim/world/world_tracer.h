#pragma once
// The synthetic world as one ray-traceable scene: every object of a
// SceneDescription tessellated (with texture coordinates), posed at time t
// and put into one lenslet::RayScene. A hit on a sphere, cylinder side or
// torus is refined to the exact surface (closed form or Newton steps from the
// facet hit), a hit on a flat facet is recomputed in double precision, so
// that depth is the exact geometry; the colour is the object's texture,
// sampled bilinearly at the hit's (u, v) at the texture's full resolution.
// Unlit: colours are albedo, there is no shading.

#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/vec3.h"
#include "pipeline/mesh/grid_mesh.h"
#include "sim/world/scene_description.h"
#include "sim/world/tessellation.h"

namespace lenslet {
class RayScene;
}

namespace lenslet::sim {

struct SurfaceSample {
  double t = 0;     // distance along the (unit) ray direction, mm
  Vec3 point_mm;    // world frame
  Vec3 normal;      // unit, facing the ray: dot(normal, dir) <= 0
  cv::Vec3b color;  // BGR
  int object = -1;  // index into SceneDescription::objects
};

struct WorldRay {
  Vec3 origin_mm;
  Vec3 dir;  // unit
  double tnear = 0;
  double tfar = std::numeric_limits<double>::infinity();
};

class WorldTracer {
 public:
  // threads: the Embree device's thread count (0 = one per online core), as
  // for RayScene. Procedural textures are rendered here, once.
  explicit WorldTracer(const SceneDescription& scene, double t_seconds = 0.0, int threads = 0);
  ~WorldTracer();
  WorldTracer(const WorldTracer&) = delete;
  WorldTracer& operator=(const WorldTracer&) = delete;

  // Re-poses the moving objects at t and rebuilds the acceleration structure
  // (nothing to do for a static scene). Not concurrent with tracing.
  void setTime(double t_seconds);
  double time() const { return time_; }

  // Closest surface along origin + t dir, t in [tnear, tfar]; dir must be a
  // unit vector. Runs on: any thread, concurrently.
  std::optional<SurfaceSample> trace(const Vec3& origin_mm, const Vec3& unit_dir, double tnear = 0,
                                     double tfar = std::numeric_limits<double>::infinity()) const;
  // The same for many rays (traced 16 at a time); out.size() must equal
  // rays.size(). Results are the same as trace() one by one.
  // Runs on: any thread, concurrently.
  void traceMany(std::span<const WorldRay> rays, std::span<std::optional<SurfaceSample>> out) const;

  // World-frame bounds of everything, of one object, and the centre of the
  // subject objects' combined bounds, at the current time.
  Aabb bounds() const { return bounds_; }
  Aabb objectBounds(size_t object) const { return objects_.at(object).bounds; }
  Vec3 subjectCentre() const;

  const SceneDescription& scene() const { return scene_; }
  size_t triangleCount() const { return indices_.size() / 3; }
  // The rendered texture of an object (empty for vertex colours).
  const cv::Mat& texture(size_t object) const { return objects_.at(object).texture; }

 private:
  struct Object {
    size_t first_vertex = 0, vertex_count = 0;
    RigidTransform pose;
    cv::Mat texture;
    bool vertex_colors = false;
    Aabb bounds;
    double refine_tolerance_mm = 1.0;
  };

  void placeObject(size_t k);
  void rebuild();
  SurfaceSample shade(uint32_t prim, float bu, float bv, float t_hit, const Vec3& o,
                      const Vec3& d) const;

  SceneDescription scene_;
  double time_ = 0;
  std::vector<Object> objects_;
  // All objects in one mesh: local and world positions, normals, uvs, colours.
  std::vector<float> local_positions_;
  std::vector<float> local_normals_;
  std::vector<float> uvs_;
  std::vector<uint8_t> bgr_;
  std::vector<float> positions_;  // world, 3 per vertex + 1 pad for Embree
  std::vector<uint32_t> indices_;
  std::vector<uint32_t> triangle_object_;
  std::vector<SurfaceKind> triangle_surface_;
  Aabb bounds_;
  std::unique_ptr<RayScene> rays_;
};

}  // namespace lenslet::sim

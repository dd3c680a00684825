// The world tracer: hits on the exact analytic surfaces, normals facing the
// ray, textures the right way round, packets agreeing with single rays.

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "sim/world/counter_random.h"
#include "sim/world/scene_description.h"
#include "sim/world/world_tracer.h"

namespace lenslet::sim {
namespace {

SceneDescription sceneFrom(std::string_view toml) {
  Result<SceneDescription> scene = parseScene(toml, "test.toml", {});
  if (!scene) {
    throw std::runtime_error(scene.error().message);
  }
  return *scene;
}

// A unit direction towards a random point of the box [-s, s]^2 x {z}.
Vec3 randomDirection(uint64_t k, double s, double z) {
  const double x = (counterUniform(7, 0, k, 1) * 2 - 1) * s;
  const double y = (counterUniform(7, 0, k, 2) * 2 - 1) * s;
  return normalized(Vec3{x, y, z});
}

TEST(SimWorldTracer, HitsLieOnTheExactSurfacesWithNormalsFacingTheRay) {
  // A coarse tessellation (16 segments) makes facets far from the true surface:
  // the refinement must still land on it.
  const SceneDescription scene = sceneFrom(R"(
[[object]]
name = "ball"
type = "sphere"
radius_mm = 100
segments = 16
pose = { position_mm = [-150, 0, 1000], rotation_deg = [10, 20, 30] }
texture = { type = "solid", color = [10, 200, 30] }
[[object]]
name = "can"
type = "cylinder"
radius_mm = 60
height_mm = 400
segments = 16
pose = { position_mm = [150, 0, 1000], rotation_deg = [0, 0, 20] }
[[object]]
name = "ring"
type = "torus"
major_radius_mm = 90
minor_radius_mm = 30
segments = 24
pose = { position_mm = [0, -250, 1200], rotation_deg = [30, 0, 0] }
)");
  WorldTracer world(scene, 0.0, 1);
  int hits[3] = {0, 0, 0};
  for (uint64_t k = 0; k < 20000; ++k) {
    const Vec3 dir = randomDirection(k, 0.4, 1.0);
    const auto s = world.trace({}, dir);
    if (!s) {
      continue;
    }
    ASSERT_GE(s->object, 0);
    ++hits[s->object];
    const ObjectDesc& o = scene.objects[static_cast<size_t>(s->object)];
    const RigidTransform pose = o.poseAt(0);
    const Vec3 local = pose.rotation.transposed() * (s->point_mm - pose.translation_mm);
    EXPECT_NEAR(norm(s->point_mm - dir * s->t), 0.0, 1e-9);
    EXPECT_LE(dot(s->normal, dir), 0.0);
    EXPECT_NEAR(norm(s->normal), 1.0, 1e-9);
    double residual = 0;
    Vec3 exact_normal;
    if (s->object == 0) {
      residual = norm(local) - 100;
      exact_normal = local / norm(local);
      EXPECT_EQ(s->color, cv::Vec3b(30, 200, 10));  // BGR of [10, 200, 30]
    } else if (s->object == 1) {
      const double rho = std::hypot(local.x, local.z);
      // Side or cap.
      residual = std::abs(std::abs(local.y) - 200) < 1e-6 ? 0.0 : rho - 60;
      exact_normal = std::abs(std::abs(local.y) - 200) < 1e-6
                         ? Vec3{0, local.y > 0 ? 1.0 : -1.0, 0}
                         : Vec3{local.x / rho, 0, local.z / rho};
    } else {
      const double rho = std::hypot(local.x, local.y);
      residual = std::hypot(rho - 90, local.z) - 30;
      const double q = std::hypot(rho - 90, local.z);
      exact_normal =
          Vec3{(rho - 90) * local.x / (rho * q), (rho - 90) * local.y / (rho * q), local.z / q};
    }
    EXPECT_NEAR(residual, 0.0, 1e-6) << "object " << s->object;
    const Vec3 world_normal = pose.rotation * exact_normal;
    EXPECT_NEAR(std::abs(dot(world_normal, s->normal)), 1.0, 1e-6) << "object " << s->object;
  }
  EXPECT_GT(hits[0], 100);
  EXPECT_GT(hits[1], 100);
  EXPECT_GT(hits[2], 100);
}

TEST(SimWorldTracer, TexturesFaceTheCameraTheRightWayRound) {
  // Dark-to-light gradients along u (left to right) and v (top to bottom).
  const SceneDescription scene = sceneFrom(R"(
[[object]]
name = "card"
type = "plane"
width_mm = 200
height_mm = 200
pose = { position_mm = [-300, 0, 1000] }
texture = { type = "gradient", colors = ["#000000", "#ffffff"], resolution = 64 }
[[object]]
name = "crate"
type = "box"
size_mm = [200, 200, 200]
pose = { position_mm = [0, 0, 1000] }
texture = { type = "gradient", angle_deg = 90, colors = ["#000000", "#ffffff"], resolution = 64 }
[[object]]
name = "globe"
type = "sphere"
radius_mm = 100
pose = { position_mm = [300, 0, 1000] }
texture = { type = "gradient", colors = ["#000000", "#ffffff"], resolution = 64 }
)");
  WorldTracer world(scene, 0.0, 1);
  auto grey = [&](const Vec3& target) {
    const auto s = world.trace({}, normalized(target));
    EXPECT_TRUE(s.has_value());
    return s ? static_cast<int>(s->color[1]) : -1;
  };
  // Plane: u grows to the camera's right.
  EXPECT_LT(grey({-380, 0, 1000}), 60);
  EXPECT_GT(grey({-220, 0, 1000}), 195);
  // Box front face: v grows downwards (image rows).
  EXPECT_LT(grey({0, -80, 900}), 60);
  EXPECT_GT(grey({0, 80, 900}), 195);
  // Sphere: the texture's centre (u = 0.5) faces the camera, u grows to the right.
  const int centre = grey({300, 0, 900});
  EXPECT_NEAR(centre, 128, 12);
  EXPECT_LT(grey({260, 0, 910}), centre);
  EXPECT_GT(grey({340, 0, 910}), centre);
}

TEST(SimWorldTracer, PacketsAgreeWithSingleRays) {
  Result<SceneDescription> scene = builtinScene("multi");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  WorldTracer world(*scene, 0.25, 2);
  std::vector<WorldRay> rays;
  for (uint64_t k = 0; k < 3001; ++k) {  // not a multiple of 16
    rays.push_back(WorldRay{{20, -10, 0}, randomDirection(k, 0.6, 1.0)});
  }
  rays[5].tfar = 10;  // stops short of everything
  std::vector<std::optional<SurfaceSample>> many(rays.size());
  world.traceMany(rays, many);
  int hits = 0;
  for (size_t k = 0; k < rays.size(); ++k) {
    const auto one = world.trace(rays[k].origin_mm, rays[k].dir, rays[k].tnear, rays[k].tfar);
    ASSERT_EQ(one.has_value(), many[k].has_value()) << k;
    if (!one) {
      continue;
    }
    ++hits;
    EXPECT_EQ(one->object, many[k]->object);
    EXPECT_DOUBLE_EQ(one->t, many[k]->t);
    EXPECT_EQ(one->color, many[k]->color);
  }
  EXPECT_FALSE(many[5].has_value());
  EXPECT_GT(hits, 2900);  // the wall is behind everything
  EXPECT_THROW(world.traceMany(rays, std::span(many).first(3)), std::invalid_argument);
}

TEST(SimWorldTracer, BoundsAndSubjectCentreFollowTheScene) {
  const SceneDescription scene = sceneFrom(R"(
subject = ["a", "b"]
[background]
distance_mm = 3000
[[object]]
name = "a"
type = "box"
size_mm = [100, 100, 100]
pose = { position_mm = [-200, 0, 1000] }
[[object]]
name = "b"
type = "box"
size_mm = [100, 100, 100]
pose = { position_mm = [200, 100, 1400] }
[[object]]
name = "not subject"
type = "sphere"
radius_mm = 50
pose = { position_mm = [0, -400, 800] }
)");
  WorldTracer world(scene, 0.0, 1);
  const Vec3 c = world.subjectCentre();
  EXPECT_NEAR(c.x, 0.0, 1e-6);
  EXPECT_NEAR(c.y, 50.0, 1e-6);
  EXPECT_NEAR(c.z, 1200.0, 1e-6);
  const Aabb b = world.bounds();
  EXPECT_NEAR(b.hi.z, 3000.0, 1e-6);  // the wall
  EXPECT_LT(b.lo.z, 760.0);           // the sphere's front
  EXPECT_EQ(scene.objects.back().name, "background");
}

}  // namespace
}  // namespace lenslet::sim

// The ground-truth EIA of a synthetic world agrees pixel for pixel with the
// polygon pipeline's EIA of a noise-free simulated capture of it, under the
// same camera-to-display mapping, and disagrees once the mapping is off.

#include "sim/world/ground_truth.h"

#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/eval/ciir.h"
#include "pipeline/eval/image_metrics.h"
#include "pipeline/render/frame_renderer.h"
#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet::sim {
namespace {

// A fronto-parallel plane 1 m away, larger than the depth camera's view, with
// a smooth (but not flat) texture: the colour camera resamples it without
// losing much, so the captured EIA can match the exact one closely.
constexpr std::string_view kPlane = R"(
[[object]]
name = "poster"
type = "plane"
width_mm = 1800
height_mm = 1500
pose = { position_mm = [0, 0, 1000] }
texture = { type = "noise", seed = 3, feature_size = 0.06, octaves = 3, colors = ["#203a80", "#f0c060"], resolution = 1024 }
)";

MappingSpec fixedMapping() {
  MappingSpec m;
  m.anchor = AnchorMode::Fixed;
  m.fixed_anchor_mm = {0, 0, 1000};
  m.scale = ScaleMode::Fixed;
  // The lens array (150 mm) then covers +-375 mm of the plane, inside the
  // colour camera's view (at 0.15 its top rows fall outside the colour image,
  // where a capture has no colour and the ground truth does).
  m.fixed_scale = 0.2;
  return m;
}

struct Case {
  cv::Mat captured, truth, truth_shifted;
};

Case renderBoth(Pickup pickup) {
  Result<SceneDescription> scene = parseScene(kPlane, "plane.toml", {});
  Result<Kinect2SimSpec> spec = defaultKinect2SimSpec();
  if (!scene || !spec) {
    throw std::runtime_error(!scene ? scene.error().message : spec.error().message);
  }
  spec->noise = false;
  SimulatedKinect2 kinect(*scene, *spec, 2);
  const RgbdFrame frame = kinect.capture(0.0, 1);

  ThreadPool pool(2);
  RenderSpec render;
  render.pickup = pickup;
  FrameRenderer renderer(DisplaySpec{}, fixedMapping(), MeshSpec{}, render, pool);
  Case out;
  const FrameResult result = renderer.render(frame, ModelMethod::Polygon, 43.0, out.captured);
  EXPECT_TRUE(result.had_depth);
  out.truth =
      renderGroundTruthEia(kinect.world(), renderer.display(), result.mapping, render, pool);
  DisplayMapping shifted = result.mapping;
  shifted.anchor_mm.x += 8.0;  // 1.6 mm on the display: a third of a lens
  out.truth_shifted =
      renderGroundTruthEia(kinect.world(), renderer.display(), shifted, render, pool);
  return out;
}

TEST(SimWorldGroundTruth, MatchesThePolygonEiaOfANoiseFreeCapture) {
  const Case c = renderBoth(Pickup::Orthoscopic);
  ASSERT_EQ(c.truth.size(), c.captured.size());
  ASSERT_EQ(c.truth.type(), CV_8UC3);
  const double psnr = psnrDb(c.truth, c.captured);
  EXPECT_GT(psnr, 35.0);
  // The comparison can fail: a slightly wrong mapping is far off.
  const double shifted = psnrDb(c.truth_shifted, c.captured);
  EXPECT_LT(shifted, psnr - 8.0) << "psnr " << psnr << " dB, shifted " << shifted << " dB";
}

TEST(SimWorldGroundTruth, DirectPickupMatchesToo) {
  const Case c = renderBoth(Pickup::Direct);
  EXPECT_GT(psnrDb(c.truth, c.captured), 35.0);
}

// A ball in front of the poster: the camera sees the ball and the poster
// around it, not the poster behind the ball.
constexpr std::string_view kBallBeforePoster = R"(
[[object]]
name = "poster"
type = "plane"
width_mm = 1800
height_mm = 1500
pose = { position_mm = [0, 0, 1000] }
texture = { type = "solid", color = "#f0c060" }

[[object]]
name = "ball"
type = "sphere"
radius_mm = 100
pose = { position_mm = [0, 0, 700] }
texture = { type = "solid", color = "#203a80" }
)";

TEST(SimWorldGroundTruth, VisibleFromCameraIsWhatTheCameraRaySeesFirst) {
  Result<SceneDescription> scene = parseScene(kBallBeforePoster, "ball.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const WorldTracer world(*scene, 0.0, 2);
  const auto front = world.trace({0, 0, 0}, {0, 0, 1});
  ASSERT_TRUE(front.has_value());
  EXPECT_NEAR(front->point_mm.z, 600.0, 1.0);
  EXPECT_TRUE(visibleFromCamera(world, front->point_mm));
  // Past the ball (its back faces away and is not traced): the poster.
  const auto behind = world.trace({0, 0, 0}, {0, 0, 1}, front->t + 250.0);
  ASSERT_TRUE(behind.has_value());
  EXPECT_NEAR(behind->point_mm.z, 1000.0, 1.0);
  EXPECT_FALSE(visibleFromCamera(world, behind->point_mm));
  // The poster beside the ball.
  EXPECT_TRUE(visibleFromCamera(world, {400, 0, 1000}));
}

// The camera-visible reference shows the poster where the full one shows
// the ball's top and side seen from the display's viewpoint: looking at the
// ball from another angle than the camera's, the two references differ, and
// only there.
TEST(SimWorldGroundTruth, CameraVisibleReferenceDropsWhatTheCameraCannotSee) {
  Result<SceneDescription> scene = parseScene(kBallBeforePoster, "ball.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const WorldTracer world(*scene, 0.0, 2);
  ThreadPool pool(2);
  const DisplayGeometry display(DisplaySpec{});
  DisplayMapping map;
  map.anchor_mm = {0, 0, 700};
  map.scale = 0.2;
  map.depth_scale = 0.2;
  map.central_depth_mm = 43.0;
  const cv::Mat full = renderGroundTruthEia(world, display, map, RenderSpec{}, pool);
  const cv::Mat visible = renderGroundTruthEia(world, display, map, RenderSpec{}, pool, 0.0, 1e9,
                                               GroundTruth::CameraVisible);
  cv::Mat diff, gray;
  cv::absdiff(full, visible, diff);
  cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
  const int differing = cv::countNonZero(gray);
  EXPECT_GT(differing, 0);
  EXPECT_LT(differing, static_cast<int>(full.total() / 4));
}

}  // namespace
}  // namespace lenslet::sim

namespace lenslet::sim {
namespace {

// The evaluation's own setting (lenslet eval): the paper's lateral scale,
// the subject's centre at the 43 mm plane, CIIR there, over the lens-array
// area; a noise-free capture of a plane facing the camera.
// truth_offset_mm moves the ground truth's anchor sideways (camera mm).
double paperScaleCiirPsnr(std::string_view scene_text, GroundTruth reference,
                          double truth_offset_mm = 0.0) {
  Result<SceneDescription> scene = parseScene(scene_text, "plane.toml", {});
  Result<Kinect2SimSpec> spec = defaultKinect2SimSpec();
  if (!scene || !spec) {
    throw std::runtime_error(!scene ? scene.error().message : spec.error().message);
  }
  spec->noise = false;
  SimulatedKinect2 kinect(*scene, *spec, 2);
  const RgbdFrame frame = kinect.capture(0.0, 1);
  ThreadPool pool(2);
  MappingSpec mapping;
  mapping.anchor = AnchorMode::Fixed;
  mapping.fixed_anchor_mm = kinect.world().subjectCentre();
  mapping.scale = ScaleMode::Paper;
  mapping.near_mm = 500.0;
  mapping.far_mm = 2000.0;
  const RenderSpec render;
  FrameRenderer renderer(DisplaySpec{}, mapping, MeshSpec{}, render, pool);
  cv::Mat eia;
  const FrameResult result = renderer.render(frame, ModelMethod::PolygonOutline, 43.0, eia);
  DisplayMapping truth_mapping = result.mapping;
  truth_mapping.anchor_mm.x += truth_offset_mm;
  const cv::Mat truth = renderGroundTruthEia(kinect.world(), renderer.display(), truth_mapping,
                                             render, pool, 500.0, 2000.0, reference);
  return psnrDb(reconstructCiir(eia, renderer.display(), 43.0, &pool),
                reconstructCiir(truth, renderer.display(), 43.0, &pool));
}

constexpr std::string_view kTextPoster = R"(
subject = ["poster"]
[[object]]
name = "poster"
type = "plane"
width_mm = 1800
height_mm = 1500
pose = { position_mm = [0, 0, 1100] }
texture = { type = "text", text = "LENSLET integral imaging 0123456789 ", rows = 150, colors = ["#141414", "#f2ead2"] }
)";

TEST(SimWorldGroundTruth, CameraIncidenceIsTheAngleToTheCamerasRay) {
  EXPECT_NEAR(cameraIncidenceDeg({0, 0, 1000}, {0, 0, -1}), 0.0, 1e-9);
  EXPECT_NEAR(cameraIncidenceDeg({0, 0, 1000}, {0, 0, 1}), 0.0, 1e-9);  // either side
  EXPECT_NEAR(cameraIncidenceDeg({0, 0, 1000}, {1, 0, 0}), 90.0, 1e-9);
  EXPECT_NEAR(cameraIncidenceDeg({1000, 0, 1000}, {0, 0, -1}), 45.0, 1e-9);
}

// The ball's rim, which the camera sees beyond 80 degrees, is what the
// camera-measured reference drops: there it shows the poster behind.
TEST(SimWorldGroundTruth, CameraMeasuredReferenceDropsTheGrazingRim) {
  Result<SceneDescription> scene = parseScene(kBallBeforePoster, "ball.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const WorldTracer world(*scene, 0.0, 2);
  ThreadPool pool(2);
  const DisplayGeometry display(DisplaySpec{});
  DisplayMapping map;
  map.anchor_mm = {0, 0, 700};
  map.scale = 0.2;
  map.depth_scale = 0.2;
  map.central_depth_mm = 43.0;
  const auto render = [&](GroundTruth reference, double max_incidence_deg) {
    return renderGroundTruthEia(world, display, map, RenderSpec{}, pool, 0.0, 1e9, reference,
                                max_incidence_deg);
  };
  const auto differing = [](const cv::Mat& a, const cv::Mat& b) {
    cv::Mat diff, gray;
    cv::absdiff(a, b, diff);
    cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
    return cv::countNonZero(gray);
  };
  const cv::Mat visible = render(GroundTruth::CameraVisible, 80.0);
  const cv::Mat measured = render(GroundTruth::CameraMeasured, 80.0);
  const int rim = differing(visible, measured);
  EXPECT_GT(rim, 0);
  // A wider limit drops less, 90 degrees nothing.
  EXPECT_LT(differing(visible, render(GroundTruth::CameraMeasured, 85.0)), rim);
  EXPECT_EQ(differing(visible, render(GroundTruth::CameraMeasured, 90.0)), 0);
}

// No sub-pixel offset between the camera's rays, the mesh, the colour
// sampling, the display's rays and the CIIR. The comparison can fail: a
// quarter of a depth pixel (0.75 mm at 1.1 m) sideways costs the text
// poster 12 dB. (Measured: smooth 59.4 dB, text 46.1 dB, shifted 33.6 dB;
// what the text loses unshifted is the colour camera's resampling.)
TEST(SimWorldGroundTruth, ANoiseFreePlaneAtThePapersScaleMatchesItsGroundTruth) {
  const double smooth = paperScaleCiirPsnr(kPlane, GroundTruth::CameraVisible);
  const double text = paperScaleCiirPsnr(kTextPoster, GroundTruth::CameraVisible);
  EXPECT_GT(smooth, 40.0);
  EXPECT_GT(text, 40.0);
  const double shifted = paperScaleCiirPsnr(kTextPoster, GroundTruth::CameraVisible, 0.75);
  EXPECT_LT(shifted, text - 6.0) << text;
}

}  // namespace
}  // namespace lenslet::sim

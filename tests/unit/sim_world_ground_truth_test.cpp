// The ground-truth EIA of a synthetic world agrees pixel for pixel with the
// polygon pipeline's EIA of a noise-free simulated capture of it, under the
// same camera-to-display mapping, and disagrees once the mapping is off.

#include <stdexcept>

#include <gtest/gtest.h>

#include "pipeline/eval/image_metrics.h"
#include "pipeline/render/frame_renderer.h"
#include "sim/world/ground_truth.h"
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

}  // namespace
}  // namespace lenslet::sim

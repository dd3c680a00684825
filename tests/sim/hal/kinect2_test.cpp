// The simulated Kinect v2 behind the simulated camera backend: the frames of
// the ray-traced world reach a consumer through the same DepthCamera path a
// real camera uses, and the same seed gives the same frames.

#include <optional>
#include <variant>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "sim/hal/sim_backends.h"

namespace lenslet::sim {
namespace {

std::vector<RgbdFrame> capture(int frames, const char* settings) {
  registerSimBackends();
  hal::SimulatedClock clock;
  const toml::table root = toml::parse(settings, std::string("sim.toml"));
  const hal::BackendContext ctx{
      clock, root["camera"]["sim"].as_table(), "sim.toml", "camera.sim", {}};
  auto made = hal::createCamera("sim", ctx);
  EXPECT_TRUE(made.ok()) << (made.ok() ? "" : made.error().message);
  hal::DepthCamera& camera = **made;
  EXPECT_TRUE(camera.start().ok());
  std::vector<RgbdFrame> got;
  while (static_cast<int>(got.size()) < frames && clock.nowNs() < 2 * hal::kNsPerSecond) {
    clock.advanceTo(clock.nowNs() + hal::kNsPerMs);
    while (std::optional<hal::CameraMessage> m = camera.take()) {
      if (auto* f = std::get_if<RgbdFrame>(&*m)) {
        got.push_back(*f);
      }
    }
  }
  camera.stop();
  return got;
}

constexpr const char* kSettings = R"(
[camera.sim]
generator = "kinect2"
[camera.sim.kinect2]
scene = "basic"
seed = 3
)";

TEST(SimHalKinect2, WorldFramesArriveThroughTheCameraInterface) {
  const std::vector<RgbdFrame> frames = capture(2, kSettings);
  ASSERT_EQ(frames.size(), 2u);
  const RgbdFrame& f = frames[0];
  EXPECT_EQ(f.depth_mm.cols, 512);
  EXPECT_EQ(f.depth_mm.rows, 424);
  EXPECT_EQ(f.color.cols, 1920);
  EXPECT_EQ(f.color.rows, 1080);
  EXPECT_EQ(f.camera.depth.width, 512);
  EXPECT_LT(frames[0].sequence, frames[1].sequence);
  EXPECT_NEAR(static_cast<double>(frames[1].timestamp_ns - frames[0].timestamp_ns), 1e9 / 30, 1e6);
  // The basic scene's box is centred 1.1 m from the camera: the centre pixel sees it.
  const float centre = f.depth_mm.at<float>(212, 256);
  EXPECT_GT(centre, 850.0f);
  EXPECT_LT(centre, 1250.0f);
}

TEST(SimHalKinect2, SameSeedSameFramesOtherSeedOtherNoise) {
  const std::vector<RgbdFrame> a = capture(1, kSettings);
  const std::vector<RgbdFrame> b = capture(1, kSettings);
  const std::vector<RgbdFrame> c = capture(1, R"(
[camera.sim]
generator = "kinect2"
[camera.sim.kinect2]
scene = "basic"
seed = 4
)");
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(cv::norm(a[0].depth_mm, b[0].depth_mm, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a[0].color, b[0].color, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a[0].depth_mm, c[0].depth_mm, cv::NORM_INF), 0.0);
}

TEST(SimHalKinect2, BadGeneratorSettingsNameTheKey) {
  registerSimBackends();
  hal::SimulatedClock clock;
  const toml::table root = toml::parse(R"(
[camera.sim]
generator = "kinect2"
[camera.sim.kinect2]
scene = "basic"
sed = 3
)",
                                       std::string("sim.toml"));
  const hal::BackendContext ctx{
      clock, root["camera"]["sim"].as_table(), "sim.toml", "camera.sim", {}};
  auto made = hal::createCamera("sim", ctx);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.error().message.find("sim.toml:6"), std::string::npos) << made.error().message;
  EXPECT_NE(made.error().message.find("sed"), std::string::npos) << made.error().message;
}

}  // namespace
}  // namespace lenslet::sim

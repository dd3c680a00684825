// The Kinect v1 backend's pure parts and its factory. The device path itself
// runs against fakenect in tests/kinect1/kinect1_fakenect_test.cpp (ctest).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/kinect1/kinect1_backend.h"
#include "hal/kinect1/kinect1_camera.h"
#include "hal/kinect1/kinect1_depth.h"

namespace lenslet::hal::kinect1 {
namespace {

TEST(HalKinect1Depth, RawDisparityToMillimetresOnKnownValues) {
  // z = 123.6 tan(raw / 2842.5 + 1.1863): tan(1.1863) = 2.4714 -> 305.46 mm;
  // raw 743: tan(1.44769) = 8.0820 -> 998.93 mm; raw 1000: tan(1.53810) = 30.576 -> 3779.2 mm.
  EXPECT_NEAR(rawDisparityToMm(0), 305.46, 0.05);
  EXPECT_NEAR(rawDisparityToMm(743), 998.93, 0.05);
  EXPECT_NEAR(rawDisparityToMm(1000), 3779.2, 0.1);
  EXPECT_EQ(rawDisparityToMm(kRawNoDepth), 0.0f);
  EXPECT_EQ(rawDisparityToMm(1092), 0.0f);  // beyond 10 m
  EXPECT_EQ(rawDisparityToMm(1093), 0.0f);  // past the pole of the fit
  EXPECT_EQ(mmToRawDisparity(0.0), kRawNoDepth);
  EXPECT_EQ(mmToRawDisparity(999.0), 743);
}

TEST(HalKinect1Depth, InverseIsWithinHalfAStep) {
  for (double mm = 400.0; mm <= 6000.0; mm += 37.0) {
    const uint16_t raw = mmToRawDisparity(mm);
    const double step = rawDisparityToMm(static_cast<uint16_t>(raw + 1)) - rawDisparityToMm(raw);
    EXPECT_LE(std::abs(rawDisparityToMm(raw) - mm), step / 2 + 1e-3) << mm;
    EXPECT_GT(rawDisparityToMm(static_cast<uint16_t>(raw + 1)),
              rawDisparityToMm(raw));  // monotonic
  }
}

TEST(HalKinect1Depth, ReadsFramesAtAnyAlignment) {
  // fakenect hands out the bytes after a PGM header: often at an odd address.
  std::vector<unsigned char> bytes(1 + 2 * kWidth * kHeight, 0);
  const uint16_t raw = 743;
  for (int i = 0; i < kWidth * kHeight; ++i) {
    std::memcpy(&bytes[1 + 2 * static_cast<size_t>(i)], &raw, 2);
  }
  const cv::Mat mm = rawToMm(bytes.data() + 1);
  EXPECT_NEAR(mm.at<float>(479, 639), 998.93, 0.05);
  EXPECT_FLOAT_EQ(registeredToMm(bytes.data() + 1).at<float>(0, 0), 743.0f);
}

CameraModel twinModel(double fx, double baseline_mm) {
  CameraModel m;
  m.depth = Intrinsics{kWidth, kHeight, fx, fx, 319.5, 239.5, {}};
  m.color = m.depth;
  m.translation_mm = Vec3{baseline_mm, 0.0, 0.0};
  return m;
}

TEST(HalKinect1Depth, RegistrationWithoutBaselineIsTheIdentity) {
  cv::Mat depth(kHeight, kWidth, CV_32FC1, cv::Scalar(1500.0f));
  depth.rowRange(0, 100).setTo(0.0f);
  const cv::Mat out = registerToColor(depth, twinModel(525.0, 0.0));
  EXPECT_LE(cv::norm(out, depth, cv::NORM_INF), 1e-3);
}

TEST(HalKinect1Depth, RegistrationShiftsByFocalTimesBaselineOverDepth) {
  // fx 500, baseline 20 mm, plane at 1000 mm: every pixel moves 10 columns right.
  const cv::Mat depth(kHeight, kWidth, CV_32FC1, cv::Scalar(1000.0f));
  const cv::Mat out = registerToColor(depth, twinModel(500.0, 20.0));
  EXPECT_EQ(cv::countNonZero(out.colRange(0, 10)), 0);
  EXPECT_EQ(cv::countNonZero(out.colRange(10, kWidth) != 1000.0f), 0);
}

TEST(HalKinect1Depth, RegistrationKeepsTheNearerSurface) {
  // Column 10 at 1 m moves 10 px, column 15 at 2 m moves 5 px: both land on 20.
  cv::Mat depth(kHeight, kWidth, CV_32FC1, cv::Scalar(0.0f));
  depth.at<float>(200, 10) = 1000.0f;
  depth.at<float>(200, 15) = 2000.0f;
  cv::Mat out = registerToColor(depth, twinModel(500.0, 20.0));
  EXPECT_FLOAT_EQ(out.at<float>(200, 20), 1000.0f);
  EXPECT_EQ(cv::countNonZero(out), 1);
  depth.at<float>(200, 10) = 0.0f;  // alone, the far one lands there
  out = registerToColor(depth, twinModel(500.0, 20.0));
  EXPECT_FLOAT_EQ(out.at<float>(200, 20), 2000.0f);
}

TEST(HalKinect1Depth, DefaultModelIsTypicalAndFramesCarryTheColourModel) {
  const CameraModel m = defaultKinect1Model();
  EXPECT_EQ(m.color.width, 640);
  EXPECT_DOUBLE_EQ(m.color.fx, 525.0);
  EXPECT_DOUBLE_EQ(m.depth.fx, 580.0);
  EXPECT_FALSE(m.colorRegisteredToDepth());
  const CameraModel r = registeredModel(m);
  EXPECT_TRUE(r.colorRegisteredToDepth());
  EXPECT_DOUBLE_EQ(r.depth.fx, 525.0);
}

toml::table parseToml(std::string_view text, std::string source) {
  return toml::parse(text, std::move(source));
}

Result<std::unique_ptr<DepthCamera>> createFrom(Clock& clock, const toml::table& root) {
  registerKinect1Backend();
  const BackendContext ctx{clock, root["camera"]["kinect1"].as_table(), "lenslet.toml",
                           "camera.kinect1", std::filesystem::path(LENSLET_SOURCE_DIR) / "config"};
  return createCamera("kinect1", ctx);
}

TEST(HalKinect1Backend, FactoryReadsItsSettingsStrictly) {
  SteadyClock clock;
  Result<std::unique_ptr<DepthCamera>> good =
      createFrom(clock, parseToml("[camera.kinect1]\nindex = 15\ncamera_file = "
                                  "\"cameras/tum-fr3-office.toml\"\n",
                                  "lenslet.toml"));
  ASSERT_TRUE(good.ok()) << good.error().message;
  // No sixteenth Kinect here: start() refuses, naming the device, and stays stopped.
  Status started = (*good)->start();
  ASSERT_FALSE(started.ok());
  EXPECT_EQ(started.error().message.rfind("kinect1 #15: ", 0), 0u) << started.error().message;
  EXPECT_FALSE((*good)->running());

  Result<std::unique_ptr<DepthCamera>> range =
      createFrom(clock, parseToml("[camera.kinect1]\nindex = 16\n", "lenslet.toml"));
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.error().message.find("lenslet.toml:2:9: camera.kinect1.index = 16: out of range"),
            std::string::npos)
      << range.error().message;

  Result<std::unique_ptr<DepthCamera>> unknown =
      createFrom(clock, parseToml("[camera.kinect1]\nserial = \"A00\"\n", "lenslet.toml"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("camera.kinect1.serial"), std::string::npos);
}

TEST(HalKinect1Backend, CameraFileMustBe640x480) {
  SteadyClock clock;
  Result<std::unique_ptr<DepthCamera>> made = createFrom(
      clock,
      parseToml("[camera.kinect1]\ncamera_file = \"cameras/kinect2-overhead.toml\"\n", "x.toml"));
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.error().message.find("a Kinect v1 model needs 640x480 [depth] and [color], not "
                                      "512x424 and "),
            std::string::npos)
      << made.error().message;
}

TEST(HalKinect1Backend, ProbeNeverThrowsAndNamesItsBackend) {
  registerKinect1Backend();
  for (const CameraInfo& info : probeKinect1Devices()) {
    EXPECT_EQ(info.backend, "kinect1");
    EXPECT_EQ(info.kind, "Kinect v1");
  }
  const std::vector<std::string> names = cameraBackends();
  EXPECT_NE(std::find(names.begin(), names.end(), "kinect1"), names.end());
}

}  // namespace
}  // namespace lenslet::hal::kinect1

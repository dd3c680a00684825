#include "pipeline/camera/camera_file.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace lenslet {
namespace {

// gmock is not linked, so substring checks print the whole message themselves.
::testing::AssertionResult hasText(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "'" << message << "' does not contain '" << part << "'";
}

const std::filesystem::path kCameras = std::filesystem::path(LENSLET_SOURCE_DIR) / "config/cameras";
const std::filesystem::path kCalib =
    std::filesystem::path(LENSLET_TEST_DATA_DIR) / "rgbd/kinect2-calib";

constexpr const char* kValid = R"(description = "test camera"
[depth]
width = 512
height = 424
fx = 364.42
fy = 364
cx = 263.35
cy = 199.57
distortion = [0.1, -0.2, 0.001, 0.002, 0.05]
[color]
width = 1920
height = 1080
fx = 1081.372
fy = 1081.372
cx = 959.5
cy = 539.5
[depth_to_color]
rotation = [1, 0, 0, 0, 1, 0, 0, 0, 1]
translation_mm = [-52.0, 0, 0.5]
)";

// The error message of parsing `text` as "bad.toml"; fails the test if it parses.
std::string errorOf(const std::string& text) {
  const Result<CameraModel> parsed = parseCameraFile(text, "bad.toml");
  if (parsed.ok()) {
    ADD_FAILURE() << "expected an error for:\n" << text;
    return {};
  }
  return parsed.error().message;
}

// kValid with the first occurrence of `from` replaced by `to`.
std::string validWith(const std::string& from, const std::string& to) {
  std::string text = kValid;
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(CameraFile, ParsesAllKeys) {
  const Result<CameraModel> parsed = parseCameraFile(kValid, "good.toml");
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  const CameraModel& m = *parsed;
  EXPECT_EQ(m.depth.width, 512);
  EXPECT_EQ(m.depth.height, 424);
  EXPECT_DOUBLE_EQ(m.depth.fx, 364.42);
  EXPECT_DOUBLE_EQ(m.depth.fy, 364.0);  // integer accepted for a float
  EXPECT_DOUBLE_EQ(m.depth.cx, 263.35);
  EXPECT_DOUBLE_EQ(m.depth.cy, 199.57);
  EXPECT_EQ(m.depth.distortion, (std::array<double, 5>{0.1, -0.2, 0.001, 0.002, 0.05}));
  EXPECT_EQ(m.color.width, 1920);
  EXPECT_FALSE(m.color.hasDistortion());  // distortion is optional
  EXPECT_EQ(m.translation_mm, (Vec3{-52, 0, 0.5}));
  EXPECT_FALSE(m.colorRegisteredToDepth());
}

TEST(CameraFile, ExtrinsicsAreOptional) {
  const std::string text = std::string(kValid).substr(0, std::string(kValid).find("[depth_to"));
  const Result<CameraModel> parsed = parseCameraFile(text, "good.toml");
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(parsed->translation_mm, Vec3{});
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(parsed->rotation.m[i], Mat3::identity().m[i]);
  }
}

TEST(CameraFile, AcceptsFourDistortionCoefficients) {
  const Result<CameraModel> parsed = parseCameraFile(
      validWith("[0.1, -0.2, 0.001, 0.002, 0.05]", "[0.1, -0.2, 0.001, 0.002]"), "good.toml");
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(parsed->depth.distortion, (std::array<double, 5>{0.1, -0.2, 0.001, 0.002, 0.0}));
}

TEST(CameraFile, EveryShippedCameraFileLoads) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(kCameras)) {
    if (entry.path().extension() != ".toml") {
      continue;
    }
    names.push_back(entry.path().filename().string());
    const Result<CameraModel> camera = loadCameraFile(entry.path());
    EXPECT_TRUE(camera.ok()) << camera.error().message;
  }
  for (const char* expected :
       {"pcl-milk-carton.toml", "tum-fr3-office.toml", "kinect2-overhead.toml",
        "kinect2-196605135147.toml", "kinect2-299150235147.toml"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
}

TEST(CameraFile, DatasetFilesHoldTheSourceNumbers) {
  const Result<CameraModel> pcl = loadCameraFile(kCameras / "pcl-milk-carton.toml");
  ASSERT_TRUE(pcl.ok()) << pcl.error().message;
  EXPECT_EQ(pcl->depth.width, 640);
  EXPECT_EQ(pcl->depth.height, 480);
  EXPECT_EQ(pcl->depth.fx, 525.0);
  EXPECT_EQ(pcl->depth.fy, 525.0);
  EXPECT_EQ(pcl->depth.cx, 319.5);
  EXPECT_EQ(pcl->depth.cy, 239.5);
  EXPECT_TRUE(pcl->colorRegisteredToDepth());

  const Result<CameraModel> tum = loadCameraFile(kCameras / "tum-fr3-office.toml");
  ASSERT_TRUE(tum.ok()) << tum.error().message;
  EXPECT_EQ(tum->depth.fx, 535.4);
  EXPECT_EQ(tum->depth.fy, 539.2);
  EXPECT_EQ(tum->depth.cx, 320.1);
  EXPECT_EQ(tum->depth.cy, 247.6);
  EXPECT_TRUE(tum->colorRegisteredToDepth());

  const Result<CameraModel> overhead = loadCameraFile(kCameras / "kinect2-overhead.toml");
  ASSERT_TRUE(overhead.ok()) << overhead.error().message;
  EXPECT_EQ(overhead->depth.width, 512);
  EXPECT_EQ(overhead->depth.height, 424);
  EXPECT_EQ(overhead->depth.fx, 364.4201);
  EXPECT_EQ(overhead->depth.fy, 364.4201);
  EXPECT_EQ(overhead->depth.cx, 263.3539);
  EXPECT_EQ(overhead->depth.cy, 199.5674);
  EXPECT_FALSE(overhead->depth.hasDistortion());
  EXPECT_TRUE(overhead->colorRegisteredToDepth());
}

cv::Mat readYamlMatrix(const std::filesystem::path& file, const char* key) {
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  EXPECT_TRUE(fs.isOpened()) << file;
  cv::Mat m;
  fs[key] >> m;
  EXPECT_FALSE(m.empty()) << file << " " << key;
  return m;
}

void expectIntrinsicsMatch(const Intrinsics& in, const std::filesystem::path& yaml, int width,
                           int height) {
  SCOPED_TRACE(yaml.string());
  const cv::Mat k = readYamlMatrix(yaml, "cameraMatrix");
  const cv::Mat d = readYamlMatrix(yaml, "distortionCoefficients");
  ASSERT_EQ(k.total(), 9u);
  ASSERT_EQ(d.total(), 5u);
  EXPECT_EQ(in.width, width);
  EXPECT_EQ(in.height, height);
  // Copied digit for digit, so equal to the last bit.
  EXPECT_EQ(in.fx, k.at<double>(0, 0));
  EXPECT_EQ(in.fy, k.at<double>(1, 1));
  EXPECT_EQ(in.cx, k.at<double>(0, 2));
  EXPECT_EQ(in.cy, k.at<double>(1, 2));
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(in.distortion[i], d.at<double>(i)) << "coefficient " << i;
  }
}

TEST(CameraFile, Kinect2FilesMatchTheCalibrationYaml) {
  for (const char* serial : {"196605135147", "299150235147"}) {
    SCOPED_TRACE(serial);
    const Result<CameraModel> camera =
        loadCameraFile(kCameras / (std::string("kinect2-") + serial + ".toml"));
    ASSERT_TRUE(camera.ok()) << camera.error().message;
    const std::filesystem::path dir = kCalib / serial;
    expectIntrinsicsMatch(camera->depth, dir / "calib_ir.yaml", 512, 424);
    expectIntrinsicsMatch(camera->color, dir / "calib_color.yaml", 1920, 1080);

    const cv::Mat r = readYamlMatrix(dir / "calib_pose.yaml", "rotation");
    const cv::Mat t = readYamlMatrix(dir / "calib_pose.yaml", "translation");
    ASSERT_EQ(r.total(), 9u);
    ASSERT_EQ(t.total(), 3u);
    for (int i = 0; i < 9; ++i) {
      EXPECT_EQ(camera->rotation.m[i], r.at<double>(i / 3, i % 3)) << "rotation " << i;
    }
    // Metres to millimetres: the file's decimal shift and x 1000 in binary may
    // differ in the last bit.
    const double tm[3] = {camera->translation_mm.x, camera->translation_mm.y,
                          camera->translation_mm.z};
    for (int i = 0; i < 3; ++i) {
      const double expected = t.at<double>(i) * 1000.0;
      EXPECT_NEAR(tm[i], expected, 1e-12 * std::abs(expected)) << "translation " << i;
    }
    EXPECT_NEAR(camera->translation_mm.x, -52.0, 0.1);
  }
}

TEST(CameraFile, RefusesUnknownKeyNamingFileLineAndKey) {
  const std::string message = errorOf(validWith("cy = 199.57", "cy = 199.57\nfocal = 3"));
  EXPECT_TRUE(hasText(message, "bad.toml:9:"));
  EXPECT_TRUE(hasText(message, "depth.focal"));
  EXPECT_TRUE(hasText(message, "unknown key"));
}

TEST(CameraFile, RefusesUnknownTable) {
  const std::string message = errorOf(validWith("[color]", "[colour]"));
  EXPECT_TRUE(hasText(message, "bad.toml:10:"));
  EXPECT_TRUE(hasText(message, "colour: unknown table"));
}

TEST(CameraFile, RefusesUnknownTopLevelKey) {
  const std::string message = errorOf(std::string("serial = 5\n") + kValid);
  EXPECT_TRUE(hasText(message, "bad.toml:1:"));
  EXPECT_TRUE(hasText(message, "serial = 5: unknown key"));
}

TEST(CameraFile, RefusesMissingFx) {
  const std::string message = errorOf(validWith("fx = 364.42\n", ""));
  EXPECT_TRUE(hasText(message, "bad.toml:2:"));  // the [depth] header
  EXPECT_TRUE(hasText(message, "depth.fx: missing"));
}

TEST(CameraFile, RefusesMissingTable) {
  const std::string text = std::string(kValid).substr(0, std::string(kValid).find("[color]"));
  const std::string message = errorOf(text);
  EXPECT_TRUE(hasText(message, "bad.toml"));
  EXPECT_TRUE(hasText(message, "[color]"));
}

TEST(CameraFile, RefusesWrongTypes) {
  {
    const std::string message = errorOf(validWith("fx = 364.42", "fx = \"364.42\""));
    EXPECT_TRUE(hasText(message, "bad.toml:5:"));
    EXPECT_TRUE(hasText(message, "depth.fx = \"364.42\""));
    EXPECT_TRUE(hasText(message, "wrong type (a string); allowed a number"));
  }
  {
    const std::string message = errorOf(validWith("width = 1920", "width = 1920.0"));
    EXPECT_TRUE(hasText(message, "bad.toml:11:"));
    EXPECT_TRUE(hasText(message, "color.width = 1920.0"));
    EXPECT_TRUE(hasText(message, "wrong type (a float); allowed an integer"));
  }
  {
    const std::string message =
        errorOf(validWith("description = \"test camera\"", "description = 3"));
    EXPECT_TRUE(hasText(message, "bad.toml:1:"));
    EXPECT_TRUE(hasText(message, "description = 3"));
  }
  {
    const std::string message = errorOf(validWith("[depth]", "[[depth]]"));
    EXPECT_TRUE(hasText(message, "bad.toml:2:"));
    EXPECT_TRUE(hasText(message, "depth = "));
    EXPECT_TRUE(hasText(message, "wrong type (an array); allowed a table"));
  }
  {
    const std::string message = errorOf(validWith("0.001, 0.002, 0.05]", "0.001, true, 0.05]"));
    EXPECT_TRUE(hasText(message, "bad.toml:9:"));
    EXPECT_TRUE(hasText(message, "depth.distortion[4] = true"));
  }
}

TEST(CameraFile, RefusesImpossibleValues) {
  EXPECT_TRUE(hasText(errorOf(validWith("width = 512", "width = 0")),
                      "bad.toml:3:9: depth.width = 0: out of range; allowed 1 .. 65535"));
  EXPECT_TRUE(hasText(errorOf(validWith("height = 424", "height = -424")),
                      "bad.toml:4:10: depth.height = -424: out of range"));
  EXPECT_TRUE(hasText(errorOf(validWith("fy = 364", "fy = 0")),
                      "bad.toml:6:6: depth.fy = 0: out of range; allowed > 0"));
  EXPECT_TRUE(hasText(errorOf(validWith("fx = 1081.372", "fx = -1081.372")),
                      "bad.toml:13:6: color.fx = -1081.372: out of range; allowed > 0"));
  EXPECT_TRUE(hasText(errorOf(validWith("cx = 263.35", "cx = nan")),
                      "depth.cx = nan: out of range; allowed any finite number"));
}

TEST(CameraFile, RefusesDistortionOfWrongLength) {
  const std::string message =
      errorOf(validWith("[0.1, -0.2, 0.001, 0.002, 0.05]", "[0.1, -0.2, 0.001]"));
  EXPECT_TRUE(hasText(message, "bad.toml:9:"));
  EXPECT_TRUE(hasText(message, "depth.distortion = [0.1, -0.2, 0.001]"));
  EXPECT_TRUE(hasText(message, "wrong length (3 elements)"));
}

TEST(CameraFile, RefusesBadRotation) {
  {
    const std::string message =
        errorOf(validWith("[1, 0, 0, 0, 1, 0, 0, 0, 1]", "[1, 0.1, 0, 0, 1, 0, 0, 0, 1]"));
    EXPECT_TRUE(hasText(message, "bad.toml:18:"));
    EXPECT_TRUE(hasText(message, "depth_to_color.rotation = [1, 0.1, 0"));
    EXPECT_TRUE(hasText(message, "not orthonormal"));
  }
  {
    const std::string message =
        errorOf(validWith("[1, 0, 0, 0, 1, 0, 0, 0, 1]", "[1, 0, 0, 0, 1, 0, 0, 0, -1]"));
    EXPECT_TRUE(hasText(message, "bad.toml:18:"));
    EXPECT_TRUE(hasText(message, "reflection"));
  }
  {
    const std::string message =
        errorOf(validWith("[1, 0, 0, 0, 1, 0, 0, 0, 1]", "[1, 0, 0, 0, 1, 0]"));
    EXPECT_TRUE(hasText(message, "bad.toml:18:"));
    EXPECT_TRUE(hasText(message, "9 numbers"));
  }
  // Within 1e-3 is accepted (calibrations are stored with rounding).
  EXPECT_TRUE(parseCameraFile(validWith("[1, 0, 0, 0, 1, 0, 0, 0, 1]",
                                        "[1, 0.0004, 0, -0.0004, 1, 0, 0, 0, 1]"),
                              "ok.toml")
                  .ok());
}

TEST(CameraFile, RefusesBadTranslation) {
  const std::string message = errorOf(validWith("[-52.0, 0, 0.5]", "[-52.0, 0]"));
  EXPECT_TRUE(hasText(message, "bad.toml:19:"));
  EXPECT_TRUE(hasText(message, "depth_to_color.translation_mm = [-52.0, 0]"));
  EXPECT_TRUE(hasText(message, "3 numbers"));
}

TEST(CameraFile, ReportsSyntaxErrorsWithLine) {
  const std::string message = errorOf(validWith("cx = 263.35", "cx = "));
  EXPECT_TRUE(hasText(message, "bad.toml:7:"));
  EXPECT_TRUE(hasText(message, "syntax"));
}

TEST(CameraFile, LoadNamesTheMissingFile) {
  const Result<CameraModel> missing = loadCameraFile("/nonexistent/cam.toml");
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(hasText(missing.error().message, "/nonexistent/cam.toml"));
}

TEST(CameraFile, LoadReportsTheRealPath) {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "lenslet_camera_file_test";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "typo.toml";
  {
    std::ofstream out(file);
    out << validWith("fx = 364.42", "fx = 364.42\nfz = 1");
  }
  const Result<CameraModel> loaded = loadCameraFile(file);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(hasText(loaded.error().message, file.string() + ":6:"));
  EXPECT_TRUE(hasText(loaded.error().message, "depth.fz"));
}

}  // namespace
}  // namespace lenslet

#include "pipeline/camera/frame_io.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/camera/camera_file.h"

namespace lenslet {
namespace {

const std::filesystem::path kCameras = std::filesystem::path(LENSLET_SOURCE_DIR) / "config/cameras";
const std::filesystem::path kRgbd = std::filesystem::path(LENSLET_TEST_DATA_DIR) / "rgbd";

::testing::AssertionResult hasText(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "'" << message << "' does not contain '" << part << "'";
}

CameraModel camera(const char* name) {
  Result<CameraModel> loaded = loadCameraFile(kCameras / name);
  if (!loaded.ok()) {
    ADD_FAILURE() << loaded.error().message;
    return {};
  }
  return *loaded;
}

std::filesystem::path tempDir() {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "lenslet_frame_io_test";
  std::filesystem::create_directories(dir);
  return dir;
}

Intrinsics sized(int width, int height) {
  Intrinsics in;
  in.width = width;
  in.height = height;
  in.fx = in.fy = 500;
  return in;
}

TEST(FrameIo, LoadsKinect2OverheadInMillimetres) {
  const CameraModel cam = camera("kinect2-overhead.toml");
  const std::filesystem::path depth = kRgbd / "kinect2-overhead/depth_0_mm.png";
  const Result<RgbdFrame> frame =
      loadRgbdFrame(cam, depth, 1000.0, kRgbd / "kinect2-overhead/color_0.png");
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->depth_mm.type(), CV_32FC1);
  EXPECT_EQ(frame->depth_mm.cols, 512);
  EXPECT_EQ(frame->depth_mm.rows, 424);
  EXPECT_EQ(frame->color.type(), CV_8UC3);
  EXPECT_EQ(frame->color.cols, 512);
  EXPECT_EQ(frame->color.rows, 424);
  EXPECT_FLOAT_EQ(frame->depth_mm.at<float>(212, 256), 694.0f);  // raw value, already mm
  // Every pixel is the raw value, holes stay 0.
  const cv::Mat raw = cv::imread(depth.string(), cv::IMREAD_UNCHANGED);
  cv::Mat raw_f;
  raw.convertTo(raw_f, CV_32F);
  EXPECT_EQ(cv::norm(raw_f, frame->depth_mm, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::countNonZero(raw == 0), 0);
  EXPECT_EQ(cv::countNonZero(frame->depth_mm == 0), cv::countNonZero(raw == 0));
}

TEST(FrameIo, LoadsPclMilkCarton) {
  const CameraModel cam = camera("pcl-milk-carton.toml");
  const Result<RgbdFrame> frame = loadRgbdFrame(cam, kRgbd / "pcl-milk-carton/depth_mm.png", 1000.0,
                                                kRgbd / "pcl-milk-carton/color.png");
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->depth_mm.size(), cv::Size(640, 480));
  EXPECT_EQ(frame->color.size(), cv::Size(640, 480));
  EXPECT_FLOAT_EQ(frame->depth_mm.at<float>(240, 320), 812.0f);
  EXPECT_TRUE(frame->camera.colorRegisteredToDepth());
}

TEST(FrameIo, LoadsTumDepthAt5000UnitsPerMetre) {
  const CameraModel cam = camera("tum-fr3-office.toml");
  const Result<RgbdFrame> frame = loadRgbdFrame(cam, kRgbd / "tum-fr3-office/depth.png", 5000.0,
                                                kRgbd / "tum-fr3-office/color.png");
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  // Raw 10920 at (row 240, column 320): 10920 / 5000 m = 2184 mm.
  EXPECT_FLOAT_EQ(frame->depth_mm.at<float>(240, 320), 2184.0f);
  EXPECT_FLOAT_EQ(frame->depth_mm.at<float>(100, 100), 11205.0f / 5.0f);
}

TEST(FrameIo, RefusesWrongSizeNamingBothSizes) {
  const CameraModel cam = camera("kinect2-overhead.toml");
  const std::filesystem::path depth = kRgbd / "pcl-milk-carton/depth_mm.png";
  const Result<cv::Mat> loaded = loadDepthImage(depth, 1000.0, cam.depth);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(hasText(loaded.error().message, depth.string()));
  EXPECT_TRUE(hasText(loaded.error().message, "640x480"));
  EXPECT_TRUE(hasText(loaded.error().message, "512x424"));

  const std::filesystem::path color = kRgbd / "pcl-milk-carton/color.png";
  const Result<cv::Mat> loaded_color = loadColorImage(color, cam.color);
  ASSERT_FALSE(loaded_color.ok());
  EXPECT_TRUE(hasText(loaded_color.error().message, color.string()));
  EXPECT_TRUE(hasText(loaded_color.error().message, "640x480"));
  EXPECT_TRUE(hasText(loaded_color.error().message, "512x424"));
}

TEST(FrameIo, RefusesEightBitDepth) {
  const CameraModel cam = camera("pcl-milk-carton.toml");
  const std::filesystem::path color = kRgbd / "pcl-milk-carton/color.png";
  const Result<cv::Mat> loaded = loadDepthImage(color, 1000.0, cam.depth);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(hasText(loaded.error().message, color.string()));
  EXPECT_TRUE(hasText(loaded.error().message, "8-bit 3-channel"));

  const std::filesystem::path grey = tempDir() / "grey8.png";
  ASSERT_TRUE(cv::imwrite(grey.string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(7))));
  const Result<cv::Mat> loaded_grey = loadDepthImage(grey, 1000.0, cam.depth);
  ASSERT_FALSE(loaded_grey.ok());
  EXPECT_TRUE(hasText(loaded_grey.error().message, grey.string()));
  EXPECT_TRUE(hasText(loaded_grey.error().message, "8-bit 1-channel"));
}

TEST(FrameIo, RefusesMissingFiles) {
  const Intrinsics in = sized(640, 480);
  const std::filesystem::path missing = tempDir() / "no-such-image.png";
  for (const Result<cv::Mat>& loaded :
       {loadDepthImage(missing, 1000.0, in), loadColorImage(missing, in), loadEiaImage(missing)}) {
    ASSERT_FALSE(loaded.ok());
    EXPECT_TRUE(hasText(loaded.error().message, missing.string()));
    EXPECT_TRUE(hasText(loaded.error().message, "does not exist"));
  }
  const Result<RgbdFrame> frame = loadRgbdFrame(
      camera("pcl-milk-carton.toml"), kRgbd / "pcl-milk-carton/depth_mm.png", 1000.0, missing);
  ASSERT_FALSE(frame.ok());
  EXPECT_TRUE(hasText(frame.error().message, missing.string()));
}

TEST(FrameIo, RefusesNonImagesAndBadUnits) {
  const Intrinsics in = sized(640, 480);
  const std::filesystem::path text = tempDir() / "not-an-image.png";
  {
    std::ofstream out(text);
    out << "hello";
  }
  const Result<cv::Mat> loaded = loadColorImage(text, in);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(hasText(loaded.error().message, text.string()));

  const std::filesystem::path depth = kRgbd / "pcl-milk-carton/depth_mm.png";
  for (double units : {0.0, -1000.0}) {
    const Result<cv::Mat> bad_units = loadDepthImage(depth, units, in);
    ASSERT_FALSE(bad_units.ok());
    EXPECT_TRUE(hasText(bad_units.error().message, depth.string()));
    EXPECT_TRUE(hasText(bad_units.error().message, "units per metre"));
  }
}

TEST(FrameIo, RefusesSixteenBitColour) {
  const std::filesystem::path depth = kRgbd / "pcl-milk-carton/depth_mm.png";
  const Result<cv::Mat> loaded = loadColorImage(depth, sized(640, 480));
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(hasText(loaded.error().message, depth.string()));
  EXPECT_TRUE(hasText(loaded.error().message, "16-bit 1-channel"));
  EXPECT_FALSE(loadEiaImage(depth).ok());
}

TEST(FrameIo, ExpandsGreyAndDropsAlpha) {
  const std::filesystem::path dir = tempDir();
  const std::filesystem::path grey = dir / "grey.png";
  const std::filesystem::path rgba = dir / "rgba.png";
  ASSERT_TRUE(cv::imwrite(grey.string(), cv::Mat(4, 6, CV_8UC1, cv::Scalar(77))));
  ASSERT_TRUE(cv::imwrite(rgba.string(), cv::Mat(4, 6, CV_8UC4, cv::Scalar(10, 20, 30, 128))));

  const Result<cv::Mat> g = loadColorImage(grey, sized(6, 4));
  ASSERT_TRUE(g.ok()) << g.error().message;
  EXPECT_EQ(g->type(), CV_8UC3);
  EXPECT_EQ(g->at<cv::Vec3b>(1, 2), cv::Vec3b(77, 77, 77));

  const Result<cv::Mat> c = loadColorImage(rgba, sized(6, 4));
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->type(), CV_8UC3);
  EXPECT_EQ(c->at<cv::Vec3b>(3, 5), cv::Vec3b(10, 20, 30));
}

TEST(FrameIo, LoadsJpegColour) {
  const std::filesystem::path jpeg = tempDir() / "colour.jpg";
  ASSERT_TRUE(cv::imwrite(jpeg.string(), cv::Mat(8, 16, CV_8UC3, cv::Scalar(200, 100, 50))));
  const Result<cv::Mat> loaded = loadColorImage(jpeg, sized(16, 8));
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded->type(), CV_8UC3);
  EXPECT_NEAR(loaded->at<cv::Vec3b>(4, 8)[0], 200, 3);
}

TEST(FrameIo, WritesAndReadsBackImages) {
  const std::filesystem::path dir = tempDir();
  cv::Mat eia(30, 40, CV_8UC3, cv::Scalar(1, 2, 3));
  eia.at<cv::Vec3b>(5, 7) = cv::Vec3b(250, 128, 0);

  const std::filesystem::path png = dir / "eia.png";
  ASSERT_TRUE(writeImage(png, eia).ok());
  const Result<cv::Mat> back = loadEiaImage(png);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->size(), eia.size());
  EXPECT_EQ(cv::norm(*back, eia, cv::NORM_INF), 0.0);

  // No extension: PNG.
  const std::filesystem::path bare = dir / "eia_without_extension";
  ASSERT_TRUE(writeImage(bare, eia).ok());
  std::ifstream in(bare, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");

  // 16-bit depth survives a PNG round trip.
  cv::Mat depth(3, 4, CV_16UC1, cv::Scalar(1234));
  const std::filesystem::path depth_png = dir / "depth16.png";
  ASSERT_TRUE(writeImage(depth_png, depth).ok());
  const Result<cv::Mat> depth_back = loadDepthImage(depth_png, 1000.0, sized(4, 3));
  ASSERT_TRUE(depth_back.ok()) << depth_back.error().message;
  EXPECT_FLOAT_EQ(depth_back->at<float>(2, 3), 1234.0f);
}

TEST(FrameIo, WriteRefusesMissingFolderAndBadFormat) {
  const cv::Mat image(3, 4, CV_8UC3, cv::Scalar(0));
  const std::filesystem::path nowhere = tempDir() / "no-such-folder" / "out.png";
  const Status s = writeImage(nowhere, image);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(hasText(s.error().message, nowhere.string()));
  EXPECT_TRUE(hasText(s.error().message, "does not exist"));

  const std::filesystem::path odd = tempDir() / "out.notaformat";
  const Status bad = writeImage(odd, image);
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(hasText(bad.error().message, odd.string()));

  const Status empty = writeImage(tempDir() / "empty.png", cv::Mat());
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(hasText(empty.error().message, "empty"));
}

TEST(FrameIo, LoadsEiaOfAnySize) {
  const std::filesystem::path file = tempDir() / "eia_840.png";
  ASSERT_TRUE(writeImage(file, cv::Mat(840, 840, CV_8UC1, cv::Scalar(9))).ok());
  const Result<cv::Mat> eia = loadEiaImage(file);
  ASSERT_TRUE(eia.ok()) << eia.error().message;
  EXPECT_EQ(eia->type(), CV_8UC3);
  EXPECT_EQ(eia->size(), cv::Size(840, 840));
}

}  // namespace
}  // namespace lenslet

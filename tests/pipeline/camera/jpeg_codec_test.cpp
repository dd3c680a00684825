// Our JPEG codec against OpenCV's: libjpeg-turbo under both, with the same
// settings, so the same pixels and the same bytes.

#include "pipeline/camera/jpeg_codec.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace lenslet {
namespace {

std::vector<uint8_t> opencvJpeg(const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(".jpg", image, bytes, params));
  return bytes;
}

std::vector<uint8_t> fileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool sameMat(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

cv::Mat pattern(int rows, int cols, int type) {
  cv::Mat image(rows, cols, type);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(image, image, cv::Size(5, 5), 1.5);  // photo-like, not pure noise
  return image;
}

TEST(JpegCodec, DecodesThePixelsOpenCvDecodes) {
  std::vector<std::vector<uint8_t>> jpegs = {
      opencvJpeg(pattern(48, 64, CV_8UC3)),
      opencvJpeg(pattern(33, 47, CV_8UC3), {cv::IMWRITE_JPEG_QUALITY, 60}),
      opencvJpeg(pattern(40, 40, CV_8UC3), {cv::IMWRITE_JPEG_PROGRESSIVE, 1}),
      opencvJpeg(pattern(30, 50, CV_8UC1)),
  };
  const std::filesystem::path corpus =
      std::filesystem::path(LENSLET_SOURCE_DIR) / "tests/fuzz/corpus/images";
  for (const char* name : {"kinect2-1920x1080.jpg", "progressive-grey.jpg", "small-16x8.jpg"}) {
    jpegs.push_back(fileBytes(corpus / name));
    ASSERT_FALSE(jpegs.back().empty()) << name;
  }
  for (size_t i = 0; i < jpegs.size(); ++i) {
    ASSERT_TRUE(isJpeg(jpegs[i])) << i;
    const Result<cv::Mat> stored = decodeJpeg(jpegs[i], JpegPixels::AsStored);
    ASSERT_TRUE(stored.ok()) << i << ": " << stored.error().message;
    EXPECT_TRUE(sameMat(*stored, cv::imdecode(jpegs[i], cv::IMREAD_UNCHANGED))) << i;
    const Result<cv::Mat> bgr = decodeJpeg(jpegs[i], JpegPixels::Bgr);
    ASSERT_TRUE(bgr.ok()) << i << ": " << bgr.error().message;
    EXPECT_TRUE(sameMat(*bgr, cv::imdecode(jpegs[i], cv::IMREAD_COLOR))) << i;
  }
}

TEST(JpegCodec, AGreyJpegStaysOneChannelUnlessBgrIsAsked) {
  const std::vector<uint8_t> grey = opencvJpeg(cv::Mat(8, 16, CV_8UC1, cv::Scalar(77)));
  const Result<cv::Mat> stored = decodeJpeg(grey, JpegPixels::AsStored);
  ASSERT_TRUE(stored.ok()) << stored.error().message;
  EXPECT_EQ(stored->type(), CV_8UC1);
  const Result<cv::Mat> bgr = decodeJpeg(grey, JpegPixels::Bgr);
  ASSERT_TRUE(bgr.ok()) << bgr.error().message;
  EXPECT_EQ(bgr->type(), CV_8UC3);
  EXPECT_EQ(bgr->at<cv::Vec3b>(4, 8), cv::Vec3b(77, 77, 77));
}

TEST(JpegCodec, DamagedBytesAreAnErrorNotACrash) {
  const std::vector<uint8_t> good = opencvJpeg(pattern(16, 16, CV_8UC3));
  const std::vector<uint8_t> header_only(good.begin(), good.begin() + 20);
  const Result<cv::Mat> cut = decodeJpeg(header_only, JpegPixels::Bgr);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find("damaged JPEG"), std::string::npos) << cut.error().message;
  EXPECT_FALSE(isJpeg(std::vector<uint8_t>{0x89, 'P', 'N', 'G'}));
  EXPECT_FALSE(decodeJpeg(std::vector<uint8_t>{0x89, 'P', 'N', 'G'}, JpegPixels::Bgr).ok());
}

// The files the tool writes as .jpg stay as they were with OpenCV.
TEST(JpegCodec, EncodesTheBytesOpenCvEncodes) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
    const cv::Mat image = pattern(48, 64, type);
    const Result<std::vector<uint8_t>> encoded = encodeJpeg(image);
    ASSERT_TRUE(encoded.ok()) << encoded.error().message;
    EXPECT_EQ(*encoded, opencvJpeg(image)) << "type " << type;
  }
  const cv::Mat image = pattern(30, 40, CV_8UC3);
  EXPECT_EQ(*encodeJpeg(image, 60), opencvJpeg(image, {cv::IMWRITE_JPEG_QUALITY, 60}));
  EXPECT_FALSE(encodeJpeg(cv::Mat(4, 4, CV_16UC1)).ok());
}

}  // namespace
}  // namespace lenslet

// Our PNG encoder against OpenCV's: the firmware no longer links imgcodecs,
// and the files it and the tool write must stay byte for byte as they were.

#include "pipeline/camera/png_encoder.h"

#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/camera/png_decoder.h"

namespace lenslet {
namespace {

std::vector<uint8_t> opencvPng(const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(".png", image, bytes, params));
  return bytes;
}

// Values that differ in every channel and row, with runs (what zlib's
// run-length strategy and the Sub filter see in real frames) and noise.
cv::Mat pattern(int rows, int cols, int type) {
  cv::Mat image(rows, cols, type);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255));
  image(cv::Rect(0, 0, cols / 2, rows / 2)).setTo(cv::Scalar(10, 20, 30, 40));
  return image;
}

TEST(PngEncoder, TheBytesAreOpenCvsForEveryLayoutItWrites) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    const cv::Mat image = pattern(37, 53, type);
    const Result<std::vector<uint8_t>> ours = encodePng(image);
    ASSERT_TRUE(ours.ok()) << ours.error().message;
    EXPECT_EQ(*ours, opencvPng(image)) << "type " << type;
  }
}

TEST(PngEncoder, TheBytesAreOpenCvsAtEveryCompressionLevel) {
  const cv::Mat image = pattern(64, 96, CV_8UC3);
  for (int level = 0; level <= 9; ++level) {
    const Result<std::vector<uint8_t>> ours = encodePng(image, level);
    ASSERT_TRUE(ours.ok()) << ours.error().message;
    EXPECT_EQ(*ours, opencvPng(image, {cv::IMWRITE_PNG_COMPRESSION, level})) << "level " << level;
  }
}

TEST(PngEncoder, AViewIntoALargerImageIsWrittenByItsOwnRows) {
  const cv::Mat big = pattern(40, 60, CV_8UC3);
  const cv::Mat view = big(cv::Rect(7, 5, 31, 17));  // not continuous
  ASSERT_FALSE(view.isContinuous());
  const Result<std::vector<uint8_t>> ours = encodePng(view);
  ASSERT_TRUE(ours.ok()) << ours.error().message;
  EXPECT_EQ(*ours, opencvPng(view.clone()));
  const Result<cv::Mat> back = decodePng(*ours);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(cv::norm(*back, view, cv::NORM_INF), 0.0);
}

TEST(PngEncoder, RefusesWhatAPngCannotHold) {
  for (const cv::Mat& image :
       {cv::Mat(), cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)), cv::Mat(4, 4, CV_8UC2, cv::Scalar(1))}) {
    const Result<std::vector<uint8_t>> encoded = encodePng(image);
    ASSERT_FALSE(encoded.ok());
    EXPECT_NE(encoded.error().message.find("8- or 16-bit images with 1, 3 or 4 channels"),
              std::string::npos)
        << encoded.error().message;
  }
}

}  // namespace
}  // namespace lenslet

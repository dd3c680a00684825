#include "pipeline/camera/png_decoder.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/camera/frame_io.h"

namespace lenslet {
namespace {

std::vector<uint8_t> encodePng(const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(".png", image, bytes, params));
  return bytes;
}

// A test image with different values in every channel and row.
cv::Mat pattern(int rows, int cols, int type) {
  cv::Mat image(rows, cols, type);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255));
  return image;
}

bool sameMat(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

std::filesystem::path tempFile(const std::string& name, const std::vector<uint8_t>& bytes) {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "lenslet_png_decoder_test";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / name;
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  return file;
}

uint32_t crc32(const uint8_t* data, size_t size) {
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t k = 0; k < size; ++k) {
    crc ^= data[k];
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
  }
  return ~crc;
}

void putBigEndian(std::vector<uint8_t>& bytes, size_t at, uint32_t value) {
  for (int k = 0; k < 4; ++k) {
    bytes[at + static_cast<size_t>(k)] = static_cast<uint8_t>(value >> (24 - 8 * k));
  }
}

TEST(PngDecoder, DecodesAsOpenCvReadsUnchanged) {
  cv::theRNG().state = 9;
  const int types[] = {CV_8UC1, CV_16UC1, CV_8UC3, CV_16UC3, CV_8UC4, CV_16UC4};
  for (int type : types) {
    const std::vector<uint8_t> bytes = encodePng(pattern(37, 53, type));
    const Result<cv::Mat> ours = decodePng(bytes);
    ASSERT_TRUE(ours.ok()) << ours.error().message;
    const cv::Mat opencv = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    EXPECT_TRUE(sameMat(*ours, opencv)) << "type " << type;
  }
  // 1-bit grey, expanded to 8 bits.
  const cv::Mat bilevel = pattern(16, 20, CV_8UC1) > 128;
  const std::vector<uint8_t> one_bit = encodePng(bilevel, {cv::IMWRITE_PNG_BILEVEL, 1});
  const Result<cv::Mat> ours = decodePng(one_bit);
  ASSERT_TRUE(ours.ok()) << ours.error().message;
  EXPECT_TRUE(sameMat(*ours, cv::imdecode(one_bit, cv::IMREAD_UNCHANGED)));
  EXPECT_EQ(cv::countNonZero(*ours), cv::countNonZero(bilevel));
}

TEST(PngDecoder, RefusesATruncatedFile) {
  const std::vector<uint8_t> whole = encodePng(pattern(64, 64, CV_8UC3));
  for (size_t keep : {size_t{8}, size_t{20}, size_t{40}, whole.size() / 2, whole.size() - 1}) {
    const std::vector<uint8_t> cut(whole.begin(), whole.begin() + static_cast<long>(keep));
    const Result<cv::Mat> decoded = decodePng(cut);
    ASSERT_FALSE(decoded.ok()) << keep;
    EXPECT_NE(decoded.error().message.find("truncated PNG"), std::string::npos)
        << keep << ": " << decoded.error().message;
  }
}

TEST(PngDecoder, RefusesADamagedFileWithLibpngsReason) {
  std::vector<uint8_t> bytes = encodePng(pattern(8, 8, CV_8UC1));
  bytes[16] ^= 0x01;  // a byte of IHDR's width: its CRC no longer matches
  const Result<cv::Mat> decoded = decodePng(bytes);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.error().message.find("damaged PNG"), std::string::npos)
      << decoded.error().message;
  EXPECT_NE(decoded.error().message.find("CRC"), std::string::npos) << decoded.error().message;
  EXPECT_FALSE(decodePng(std::vector<uint8_t>{'n', 'o', 't', ' ', 'p', 'n', 'g', '!'}).ok());
}

TEST(PngDecoder, ChecksTheDeclaredSizeAgainstTheBytesBeforeAllocating) {
  // A valid header (CRC fixed up) declaring 30000 x 30000 RGB pixels, 2.7 GB,
  // in a file of a few hundred bytes.
  std::vector<uint8_t> bytes = encodePng(pattern(8, 8, CV_8UC3));
  putBigEndian(bytes, 16, 30000);
  putBigEndian(bytes, 20, 30000);
  putBigEndian(bytes, 29, crc32(bytes.data() + 12, 17));
  const Result<cv::Mat> decoded = decodePng(bytes);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.error().message.find("30000x30000"), std::string::npos)
      << decoded.error().message;
  EXPECT_NE(decoded.error().message.find("more than its " + std::to_string(bytes.size()) +
                                         " bytes can hold"),
            std::string::npos)
      << decoded.error().message;
}

// Issue 9: a truncated PNG printed libpng's own "libpng error: Read Error" on
// stderr before our message.
TEST(PngDecoder, ATruncatedPngPrintsNothingAndTheErrorNamesTheFile) {
  const std::vector<uint8_t> whole = encodePng(pattern(48, 64, CV_8UC3));
  const std::vector<uint8_t> cut(whole.begin(),
                                 whole.begin() + static_cast<long>(whole.size() / 2));
  const std::filesystem::path file = tempFile("truncated.png", cut);
  Intrinsics size;
  size.width = 64;
  size.height = 48;
  testing::internal::CaptureStderr();
  const Result<cv::Mat> colour = loadColorImage(file, size);
  const Result<cv::Mat> eia = loadEiaImage(file);
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "");
  ASSERT_FALSE(colour.ok());
  ASSERT_FALSE(eia.ok());
  EXPECT_NE(colour.error().message.find(file.string()), std::string::npos)
      << colour.error().message;
  EXPECT_NE(colour.error().message.find("truncated PNG"), std::string::npos)
      << colour.error().message;
  // The whole file still loads, to the same pixels as OpenCV's reader.
  const std::filesystem::path good = tempFile("whole.png", whole);
  const Result<cv::Mat> loaded = loadColorImage(good, size);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_TRUE(sameMat(*loaded, cv::imread(good.string(), cv::IMREAD_COLOR)));
}

}  // namespace
}  // namespace lenslet

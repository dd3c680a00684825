// Sizes read from files and devices are checked against the bytes there
// before anything is allocated (issue 9): one test per bound, each with the
// input that would otherwise allocate gigabytes or loop for hours.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "hal/kinect2/color_jpeg_decoder.h"
#include "hal/replay/recording_reader.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/io/mesh_reader.h"

namespace lenslet {
namespace {

using namespace std::string_literals;

::testing::AssertionResult hasText(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "'" << message << "' does not contain '" << part << "'";
}

std::string binaryPlyHeader(const std::string& vertex_count) {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + vertex_count +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n";
}

// Issue 9: 400 bytes declaring 3 483 434 834 vertices made the reader reserve
// 42 GB before it looked at the body.
TEST(ParserBounds, BinaryPlyCountIsCheckedAgainstTheBytesLeft) {
  std::string ply = binaryPlyHeader("3483434834");
  const size_t body = 400 - ply.size();
  ply.resize(400, '\0');
  const Result<MeshData> mesh = parsePly(ply, "huge.ply");
  ASSERT_FALSE(mesh.ok());
  EXPECT_TRUE(hasText(mesh.error().message, "huge.ply: element vertex declares 3483434834"));
  // 12 bytes a vertex (three floats): the body holds at most body / 12.
  EXPECT_TRUE(hasText(mesh.error().message, "the " + std::to_string(body) + " bytes left"));
  EXPECT_TRUE(hasText(mesh.error().message, "hold at most " + std::to_string(body / 12)));
}

TEST(ParserBounds, BinaryPlyCountThatFitsExactlyIsRead) {
  // Three vertices and one face: 3 * 12 + (1 + 3 * 4) bytes, nothing spare.
  std::string ply = binaryPlyHeader("3");
  const float xyz[9] = {0, 0, 1, 1, 0, 1, 0, 1, 1};
  ply.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
  ply.push_back(3);
  for (int32_t index : {0, 1, 2}) {
    ply.append(reinterpret_cast<const char*>(&index), sizeof index);
  }
  const Result<MeshData> mesh = parsePly(ply, "exact.ply");
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->vertexCount(), 3u);
  EXPECT_EQ(mesh->triangleCount(), 1u);
  // Without the face and one byte of the last vertex, three vertices no
  // longer fit.
  ply.resize(ply.size() - 13 - 1);
  const Result<MeshData> short_mesh = parsePly(ply, "short.ply");
  ASSERT_FALSE(short_mesh.ok());
  EXPECT_TRUE(hasText(short_mesh.error().message,
                      "element vertex declares 3 records, but the 35 bytes left in the file "
                      "hold at most 2"));
}

TEST(ParserBounds, AsciiPlyCountIsCheckedAgainstTheBytesLeft) {
  // Each value takes at least one character and one separator.
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 2000000000\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n";
  const Result<MeshData> mesh = parsePly(ply, "ascii.ply");
  ASSERT_FALSE(mesh.ok());
  EXPECT_TRUE(hasText(mesh.error().message, "element vertex declares 2000000000"));
  EXPECT_TRUE(hasText(mesh.error().message, "hold at most 2"));
}

TEST(ParserBounds, PlyElementsWithoutPropertiesAreNotLoopedOver) {
  // 10^18 records of nothing: skipped at once (a loop over them never ends).
  const std::string ply =
      "ply\nformat ascii 1.0\nelement nothing 1000000000000000000\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 1\n1 0 1\n0 1 1\n3 0 1 2\n";
  const Result<MeshData> mesh = parsePly(ply, "nothing.ply");
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->triangleCount(), 1u);
}

TEST(ParserBounds, AsciiPlyListLengthBeyondItsTypeIsRefused) {
  // A uchar list length of 1e300 converted to an integer was undefined.
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 1\n1 0 1\n0 1 1\n1e300 0 1 2\n";
  const Result<MeshData> mesh = parsePly(ply, "list.ply");
  ASSERT_FALSE(mesh.ok());
  EXPECT_TRUE(hasText(mesh.error().message, "bad list length"));
}

TEST(ParserBounds, TextureCoordinatesBeyondFloatAreRefused) {
  const std::string obj = "v 0 0 1\nv 1 0 1\nv 0 1 1\nvt 1e300 0\nf 1/1 2/1 3/1\n";
  const Result<MeshData> mesh = parseObj(obj, "uv.obj");
  ASSERT_FALSE(mesh.ok());
  EXPECT_TRUE(hasText(mesh.error().message, "non-finite texture coordinate"));
}

TEST(ParserBounds, LensletPlyCountsAreCheckedAgainstTheBody) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment written by lenslet\nelement vertex "
      "2147483647\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nelement face 0\n"
      "property list uchar int vertex_indices\nend_header\n";
  const Result<MeshData> mesh = parsePly(header + std::string(64, '\0'), "big.ply");
  ASSERT_FALSE(mesh.ok());
  // 15 bytes a vertex (three floats, three bytes): 64 bytes hold 4.
  EXPECT_TRUE(hasText(mesh.error().message,
                      "element vertex declares 2147483647 records, but the 64 bytes left in the "
                      "file hold at most 4"));
}

TEST(ParserBounds, RecordingIndexIsParsedFromText) {
  const std::string csv =
      "index,sequence,timestamp_ns,depth,color,color_as_sent\n"
      "1,0,5,depth/000001.png,,\n"
      "2,1,9,depth/000002.png,color/000002.jpg,color_as_sent/000002.jpg\n";
  const Result<std::vector<hal::replay::RecordingEntry>> entries =
      hal::replay::parseRecordingIndex(csv, "rec/frames.csv");
  ASSERT_TRUE(entries.ok()) << entries.error().message;
  ASSERT_EQ(entries->size(), 2u);
  EXPECT_EQ((*entries)[1].timestamp_ns, 9);
  EXPECT_EQ((*entries)[1].color_as_sent_file, "color_as_sent/000002.jpg");
  EXPECT_EQ((*entries)[1].line, 3);
  const Result<std::vector<hal::replay::RecordingEntry>> bad =
      hal::replay::parseRecordingIndex(csv + "4,2,10,depth/000004.png,,\n", "rec/frames.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(hasText(bad.error().message, "rec/frames.csv:4: index '4' should be 3"));
  EXPECT_FALSE(hal::replay::parseRecordingIndex("", "rec/frames.csv").ok());
}

// The position of the size in a baseline JPEG's SOF0 segment.
size_t sofSize(const std::vector<uint8_t>& jpeg) {
  for (size_t k = 2; k + 9 < jpeg.size(); ++k) {
    if (jpeg[k] == 0xFF && jpeg[k + 1] == 0xC0) {
      return k + 5;  // FF C0, length (2), precision (1), height (2), width (2)
    }
  }
  ADD_FAILURE() << "no SOF0 in the JPEG";
  return 0;
}

TEST(ParserBounds, KinectJpegSizeIsCheckedBeforeTheImageIsAllocated) {
  cv::Mat small(8, 16, CV_8UC3, cv::Scalar(10, 20, 30));
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", small, jpeg));
  hal::kinect2::ColorJpegDecoder decoder;
  const Result<cv::Mat> decoded = decoder.decode(jpeg);
  ASSERT_FALSE(decoded.ok());
  EXPECT_TRUE(hasText(decoded.error().message, "16x8, expected the Kinect v2's 1920x1080"));
  // A header declaring 30000 x 20000 (1.8 GB of BGR) in a few hundred bytes.
  const size_t at = sofSize(jpeg);
  ASSERT_GT(at, 0u);
  jpeg[at] = 20000 >> 8;
  jpeg[at + 1] = 20000 & 0xFF;
  jpeg[at + 2] = 30000 >> 8;
  jpeg[at + 3] = 30000 & 0xFF;
  const Result<cv::Mat> huge = decoder.decode(jpeg);
  ASSERT_FALSE(huge.ok());
  EXPECT_TRUE(hasText(huge.error().message, "30000x20000, expected"));
}

TEST(ParserBounds, ColourJpegSizeIsCheckedAgainstTheCameraFileBeforeDecoding) {
  cv::Mat small(8, 16, CV_8UC3, cv::Scalar(10, 20, 30));
  std::vector<uint8_t> jpeg, progressive;
  ASSERT_TRUE(cv::imencode(".jpg", small, jpeg));
  ASSERT_TRUE(cv::imencode(".jpg", small, progressive, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  EXPECT_EQ(jpegHeaderSize(jpeg), cv::Size(16, 8));
  EXPECT_EQ(jpegHeaderSize(progressive), cv::Size(16, 8));
  EXPECT_FALSE(jpegHeaderSize(std::vector<uint8_t>(jpeg.begin(), jpeg.begin() + 20)).has_value());
  const size_t at = sofSize(jpeg);
  ASSERT_GT(at, 0u);
  jpeg[at] = 20000 >> 8;
  jpeg[at + 1] = 20000 & 0xFF;
  jpeg[at + 2] = 30000 >> 8;
  jpeg[at + 3] = 30000 & 0xFF;
  const std::filesystem::path file =
      std::filesystem::path(testing::TempDir()) / "lenslet_parser_bounds_huge.jpg";
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(jpeg.data()), static_cast<std::streamsize>(jpeg.size()));
  Intrinsics expected;
  expected.width = 16;
  expected.height = 8;
  const Result<cv::Mat> colour = loadColorImage(file, expected);
  ASSERT_FALSE(colour.ok());
  EXPECT_TRUE(hasText(colour.error().message,
                      "is 30000x20000, but the camera file's colour camera is 16x8"));
}

}  // namespace
}  // namespace lenslet

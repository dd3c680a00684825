#include "pipeline/camera/frame_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/camera/jpeg_codec.h"
#include "pipeline/camera/png_decoder.h"

namespace lenslet {

namespace {

// "8-bit 3-channel", "16-bit 1-channel", "32-bit float 1-channel".
std::string describeType(int type) {
  const char* depth = "unknown-depth";
  switch (CV_MAT_DEPTH(type)) {
    case CV_8U:
      depth = "8-bit";
      break;
    case CV_8S:
      depth = "8-bit signed";
      break;
    case CV_16U:
      depth = "16-bit";
      break;
    case CV_16S:
      depth = "16-bit signed";
      break;
    case CV_32S:
      depth = "32-bit integer";
      break;
    case CV_32F:
      depth = "32-bit float";
      break;
    case CV_64F:
      depth = "64-bit float";
      break;
    case CV_16F:
      depth = "16-bit float";
      break;
    default:
      break;
  }
  return fmt::format("{} {}-channel", depth, CV_MAT_CN(type));
}

}  // namespace

std::optional<cv::Size> jpegHeaderSize(std::span<const uint8_t> bytes) {
  if (bytes.size() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8) {
    return std::nullopt;
  }
  size_t at = 2;
  while (at + 4 <= bytes.size()) {
    if (bytes[at] != 0xFF) {
      return std::nullopt;  // not at a marker: damaged, OpenCV will say so
    }
    const uint8_t marker = bytes[at + 1];
    if (marker == 0xFF) {
      at += 1;  // fill byte
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {
      at += 2;  // markers without a length
      continue;
    }
    const size_t length = static_cast<size_t>(bytes[at + 2]) << 8 | bytes[at + 3];
    // SOF0-SOF15 but DHT (C4), JPG (C8) and DAC (CC): precision, height, width.
    const bool frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame) {
      if (length < 7 || at + 9 > bytes.size()) {
        return std::nullopt;
      }
      const int height = bytes[at + 5] << 8 | bytes[at + 6];
      const int width = bytes[at + 7] << 8 | bytes[at + 8];
      return cv::Size(width, height);
    }
    if (marker == 0xDA || marker == 0xD9 || length < 2) {
      return std::nullopt;  // scan data or the end before any frame header
    }
    at += 2 + length;
  }
  return std::nullopt;
}

namespace {

// readImageFile; for a JPEG whose size is known (a colour image), the size in
// its header is checked first, as a few bytes can declare 65500 x 65500
// pixels.
Result<cv::Mat> readImage(const std::filesystem::path& path, const char* what,
                          const Intrinsics* expected) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return Error::io(fmt::format("{} '{}' does not exist", what, path.string()));
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    return Error::io(fmt::format("{} '{}' is not a regular file", what, path.string()));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Error::io(
        fmt::format("{} '{}' cannot be opened: {}", what, path.string(), std::strerror(errno)));
  }
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (in.bad()) {
    return Error::io(fmt::format("{} '{}' cannot be read", what, path.string()));
  }
  if (const std::optional<cv::Size> size = jpegHeaderSize(bytes);
      size && expected != nullptr &&
      (size->width != expected->width || size->height != expected->height)) {
    return Error::io(fmt::format("{} '{}' is {}x{}, but the camera file's colour camera is {}x{}",
                                 what, path.string(), size->width, size->height, expected->width,
                                 expected->height));
  }
  // PNG through libpng and JPEG through libjpeg-turbo, each with its
  // messages kept off stderr; OpenCV's imgcodecs is not linked.
  Result<cv::Mat> image = Error::io("not a PNG or JPEG (their signatures are missing)");
  if (isPng(bytes)) {
    image = decodePng(bytes);
  } else if (isJpeg(bytes)) {
    image = decodeJpeg(bytes, JpegPixels::AsStored);
  }
  if (!image) {
    return Error::io(
        fmt::format("{} '{}' cannot be decoded: {}", what, path.string(), image.error().message));
  }
  return image;
}

}  // namespace

Result<cv::Mat> readImageFile(const std::filesystem::path& path, const char* what) {
  return readImage(path, what, nullptr);
}

namespace {

Status checkSize(const cv::Mat& image, const std::filesystem::path& path, const char* what,
                 const Intrinsics& expected, const char* camera) {
  if (image.cols != expected.width || image.rows != expected.height) {
    return Error::io(fmt::format("{} '{}' is {}x{}, but the camera file's {} camera is {}x{}", what,
                                 path.string(), image.cols, image.rows, camera, expected.width,
                                 expected.height));
  }
  return Ok{};
}

// 8-bit 1/3/4-channel to BGR.
Result<cv::Mat> toBgr8(const cv::Mat& image, const std::filesystem::path& path, const char* what) {
  if (image.depth() != CV_8U) {
    return Error::io(fmt::format("{} '{}' is {}, expected 8-bit with 1, 3 or 4 channels", what,
                                 path.string(), describeType(image.type())));
  }
  cv::Mat bgr;
  switch (image.channels()) {
    case 1:
      cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
      break;
    case 3:
      bgr = image;
      break;
    case 4:
      cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
      break;
    default:
      return Error::io(fmt::format("{} '{}' is {}, expected 8-bit with 1, 3 or 4 channels", what,
                                   path.string(), describeType(image.type())));
  }
  return bgr;
}

}  // namespace

Result<cv::Mat> loadDepthImage(const std::filesystem::path& path, double units_per_metre,
                               const Intrinsics& expected) {
  constexpr const char* kWhat = "depth image";
  if (!(units_per_metre > 0.0) || !std::isfinite(units_per_metre)) {
    return Error::io(fmt::format("depth image '{}': units per metre must be > 0, found {}",
                                 path.string(), units_per_metre));
  }
  Result<cv::Mat> raw = readImageFile(path, kWhat);
  if (!raw) {
    return raw;
  }
  if (raw->type() != CV_16UC1) {
    return Error::io(fmt::format("depth image '{}' is {}, expected 16-bit 1-channel", path.string(),
                                 describeType(raw->type())));
  }
  if (Status s = checkSize(*raw, path, kWhat, expected, "depth"); !s) {
    return s.error();
  }
  cv::Mat depth_mm;
  raw->convertTo(depth_mm, CV_32FC1, 1000.0 / units_per_metre);  // 0 maps to 0: no depth
  return depth_mm;
}

Result<cv::Mat> loadColorImage(const std::filesystem::path& path, const Intrinsics& expected) {
  constexpr const char* kWhat = "colour image";
  Result<cv::Mat> raw = readImage(path, kWhat, &expected);
  if (!raw) {
    return raw;
  }
  Result<cv::Mat> bgr = toBgr8(*raw, path, kWhat);
  if (!bgr) {
    return bgr;
  }
  if (Status s = checkSize(*bgr, path, kWhat, expected, "colour"); !s) {
    return s.error();
  }
  return bgr;
}

Result<RgbdFrame> loadRgbdFrame(const CameraModel& camera, const std::filesystem::path& depth,
                                double units_per_metre, const std::filesystem::path& color) {
  Result<cv::Mat> depth_mm = loadDepthImage(depth, units_per_metre, camera.depth);
  if (!depth_mm) {
    return depth_mm.error();
  }
  Result<cv::Mat> bgr = loadColorImage(color, camera.color);
  if (!bgr) {
    return bgr.error();
  }
  RgbdFrame frame;
  frame.depth_mm = std::move(depth_mm).value();
  frame.color = std::move(bgr).value();
  frame.camera = camera;
  return frame;
}

Status writeImage(const std::filesystem::path& path, const cv::Mat& image,
                  int png_compression_level) {
  if (image.empty()) {
    return Error::io(fmt::format("cannot write image '{}': the image is empty", path.string()));
  }
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    return Error::io(fmt::format("cannot write image '{}': folder '{}' does not exist",
                                 path.string(), folder.string()));
  }
  // Encoded in memory so that a missing extension can mean PNG, and so that
  // write failures are ours to report with the path.
  std::string extension = path.has_extension() ? path.extension().string() : ".png";
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  Result<std::vector<uint8_t>> encoded = Error::io(
      fmt::format("only PNG (.png) and JPEG (.jpg, .jpeg) are written, not {}", extension));
  if (extension == ".png") {
    encoded = encodePng(image, png_compression_level);
  } else if (extension == ".jpg" || extension == ".jpeg") {
    encoded = encodeJpeg(image);
  }
  if (!encoded) {
    return Error::io(fmt::format("cannot write image '{}' ({}): {}", path.string(),
                                 describeType(image.type()), encoded.error().message));
  }
  const std::vector<uint8_t>& bytes = *encoded;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return Error::io(
        fmt::format("cannot open image '{}' for writing: {}", path.string(), std::strerror(errno)));
  }
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    return Error::io(
        fmt::format("writing image '{}' failed: {}", path.string(), std::strerror(errno)));
  }
  return Ok{};
}

Result<cv::Mat> loadEiaImage(const std::filesystem::path& path) {
  constexpr const char* kWhat = "element image";
  Result<cv::Mat> raw = readImageFile(path, kWhat);
  if (!raw) {
    return raw;
  }
  return toBgr8(*raw, path, kWhat);
}

}  // namespace lenslet

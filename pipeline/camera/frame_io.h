#pragma once
// Loading RGB-D frames and element images from image files, checked against the
// camera file, and writing images. Every failure names the file and says what
// was found against what was expected.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/camera_model.h"
#include "pipeline/camera/png_encoder.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"

namespace lenslet {

// The image in a PNG or JPEG file as stored (what cv::imread gives with
// cv::IMREAD_UNCHANGED), decoded by png_decoder.h and jpeg_codec.h, so that a
// damaged one prints nothing (libpng's default handler would print on
// stderr) and the Error is the only message. Other formats are refused.
// `what` names the file in messages ("colour image").
Result<cv::Mat> readImageFile(const std::filesystem::path& path, const char* what);

// The width and height in a JPEG's frame header (SOFn), or nothing if the
// bytes are not a JPEG or end before one. loadColorImage checks it against
// the camera file before the image is decoded.
std::optional<cv::Size> jpegHeaderSize(std::span<const uint8_t> bytes);

// Single-channel 16-bit depth image (PNG) of expected.width x expected.height,
// in units_per_metre (1000 for mm, 5000 for TUM), to CV_32FC1 millimetres.
// 0 stays 0 (no depth).
Result<cv::Mat> loadDepthImage(const std::filesystem::path& path, double units_per_metre,
                               const Intrinsics& expected);

// 8-bit colour image (PNG or JPEG) of expected.width x expected.height with
// 1, 3 or 4 channels to CV_8UC3 BGR (grey is expanded, alpha dropped).
Result<cv::Mat> loadColorImage(const std::filesystem::path& path, const Intrinsics& expected);

// Depth at camera.depth's size and colour at camera.color's; sequence and
// timestamp stay 0.
Result<RgbdFrame> loadRgbdFrame(const CameraModel& camera, const std::filesystem::path& depth,
                                double units_per_metre, const std::filesystem::path& color);

// Writes PNG (.png, or no extension) or JPEG (.jpg, .jpeg; quality 95), the
// bytes cv::imwrite writes, as the extension says. The folder must exist.
// png_compression_level: as encodePng's.
Status writeImage(const std::filesystem::path& path, const cv::Mat& image,
                  int png_compression_level = kPngFastDefault);

// An element image array of any size, 8-bit with 1, 3 or 4 channels, to
// CV_8UC3 BGR.
Result<cv::Mat> loadEiaImage(const std::filesystem::path& path);

}  // namespace lenslet

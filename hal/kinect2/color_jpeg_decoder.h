#pragma once
// Decodes the Kinect v2's colour JPEGs with libjpeg-turbo to 1920x1080 BGR,
// un-mirrored (the device's images are mirrored, docs/spec/kinect2-usb.md §5.8 and §7).

#include <cstdint>
#include <span>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"

namespace lenslet::hal::kinect2 {

class ColorJpegDecoder {
 public:
  ColorJpegDecoder();  // throws std::runtime_error if libjpeg-turbo cannot start
  ~ColorJpegDecoder();
  ColorJpegDecoder(const ColorJpegDecoder&) = delete;
  ColorJpegDecoder& operator=(const ColorJpegDecoder&) = delete;

  // CV_8UC3 BGR, flipped left-right, at eighths/8 of 1920x1080 (1 .. 8:
  // libjpeg-turbo's scaled decode, which skips the finer DCT coefficients
  // instead of decoding them and resizing); an Error for a damaged JPEG or
  // one of another size than 1920x1080 (refused before anything is
  // allocated). Throws std::invalid_argument for eighths outside 1 .. 8.
  // Runs on: one thread at a time.
  Result<cv::Mat> decode(std::span<const uint8_t> jpeg, int eighths = 8);

 private:
  void* handle_;  // tjhandle
};

}  // namespace lenslet::hal::kinect2

#pragma once
// JPEG decoding and encoding through libjpeg-turbo's TurboJPEG API, without
// OpenCV's imgcodecs. Both use what OpenCV's libjpeg path uses (the accurate
// integer DCT, smooth chroma upsampling, 4:2:0 chroma when encoding), so
// the pixels decoded and the bytes encoded are the ones cv::imdecode and
// cv::imencode give; the header's size is checked before the image is
// allocated.

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"

namespace lenslet {

// True if the bytes start with a JPEG's SOI marker (FF D8 FF).
bool isJpeg(std::span<const uint8_t> bytes);

enum class JpegPixels {
  AsStored,  // grey JPEGs to CV_8UC1, colour ones to CV_8UC3 BGR (cv::IMREAD_UNCHANGED)
  Bgr,       // CV_8UC3 BGR always, grey repeated (cv::IMREAD_COLOR)
};

// The decoded image, or an Error saying what is wrong without naming the
// source (the caller does). A damaged scan that libjpeg can still finish
// (a truncated file) decodes, as with OpenCV; CMYK JPEGs are refused.
Result<cv::Mat> decodeJpeg(std::span<const uint8_t> bytes, JpegPixels pixels);

// CV_8UC1 grey or CV_8UC3 BGR (CV_8UC4 BGRA: alpha dropped) at the given
// quality (1..100; 95 is OpenCV's default).
Result<std::vector<uint8_t>> encodeJpeg(const cv::Mat& image, int quality = 95);

}  // namespace lenslet

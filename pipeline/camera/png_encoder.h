#pragma once
// PNG encoding through libpng, without OpenCV's imgcodecs (and the GDAL,
// x265 and ICU it brings into a program). The bytes are those that
// cv::imencode(".png", image, params) writes for the same image and
// compression level: the same IHDR, filters, zlib level and strategy, and
// BGR(A) stored as RGB(A), 16 bits big-endian.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"

namespace lenslet {

// OpenCV's default when no level is given: the Sub filter on every row,
// zlib level 1 and run-length matching (fast, for large frames).
constexpr int kPngFastDefault = -1;

// An 8- or 16-bit image with 1 (grey), 3 (BGR) or 4 (BGRA) channels.
// compression_level 0..9 (as IMWRITE_PNG_COMPRESSION: libpng's filter
// choice, zlib's default strategy) or kPngFastDefault. An Error, without
// the destination's name, for any other image.
Result<std::vector<uint8_t>> encodePng(const cv::Mat& image,
                                       int compression_level = kPngFastDefault);

}  // namespace lenslet

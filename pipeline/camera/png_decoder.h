#pragma once
// PNG decoding with libpng's errors and warnings kept to ourselves.
//
// OpenCV's imread decodes PNGs through libpng's default error handler, which
// prints "libpng error: ..." (and "libpng warning: ...") on stderr before
// OpenCV returns an empty image. This decoder installs its own handlers, so
// the only message is the Error it returns, and it checks the header's size
// against the bytes there before allocating the image.
//
// The result is what cv::imread(..., cv::IMREAD_UNCHANGED) gives: 8 or 16
// bits per channel; grey (1 channel, any tRNS ignored), BGR (3), or BGRA (4)
// for images with alpha (grey with alpha included) or a tRNS chunk; palette
// images expanded; 1-, 2- and 4-bit grey expanded to 8 bits.

#include <cstdint>
#include <span>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"

namespace lenslet {

// True if the bytes start with the 8-byte PNG signature.
bool isPng(std::span<const uint8_t> bytes);

// The decoded image, or an Error saying what is wrong, without naming the
// source (the caller does): e.g. "truncated PNG (the file ends before the
// image does)", "damaged PNG: IHDR: CRC error" (libpng's words), or a size
// that the file's bytes cannot hold.
Result<cv::Mat> decodePng(std::span<const uint8_t> bytes);

}  // namespace lenslet

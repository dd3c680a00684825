#pragma once
// From the bytes of a dequeued V4L2 buffer to the frame's images: depth in
// millimetres (CV_32FC1) and colour in BGR (CV_8UC3). Pure functions; a
// buffer too short for its format is an Error, not a crash.

#include <cstddef>
#include <cstdint>

#include <opencv2/core/mat.hpp>

#include "hal/v4l2/v4l2_device.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::v4l2 {

constexpr uint32_t kPixZ16 = fourcc('Z', '1', '6', ' ');   // 16-bit depth, little-endian
constexpr uint32_t kPixY16 = fourcc('Y', '1', '6', ' ');   // 16-bit grey, little-endian
constexpr uint32_t kPixYuyv = fourcc('Y', 'U', 'Y', 'V');  // YUV 4:2:2, Y0 U Y1 V
constexpr uint32_t kPixMjpeg = fourcc('M', 'J', 'P', 'G');
constexpr uint32_t kPixRgb24 = fourcc('R', 'G', 'B', '3');  // R G B bytes

// Z16 or Y16: each 16-bit value times scale_mm; 0 stays 0 (no depth).
Result<cv::Mat> depthToMillimetres(const uint8_t* data, size_t bytesused, const PixFormat& format,
                                   double scale_mm);

// YUYV, MJPG or RGB3 to BGR. YUYV is read as BT.601 limited range (the
// V4L2 default for YUV formats): R = 1.164 (Y - 16) + 1.596 (V - 128), etc.
Result<cv::Mat> colorToBgr(const uint8_t* data, size_t bytesused, const PixFormat& format);

}  // namespace lenslet::hal::v4l2

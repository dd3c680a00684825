#include "hal/v4l2/v4l2_pixels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/camera/jpeg_codec.h"

namespace lenslet::hal::v4l2 {
namespace {

// bytesperline may be 0 from a lax driver: then rows are packed.
size_t strideOf(const PixFormat& format, size_t bytes_per_pixel) {
  const size_t packed = static_cast<size_t>(format.width) * bytes_per_pixel;
  return std::max<size_t>(format.bytesperline, packed);
}

Status checkSize(size_t bytesused, const PixFormat& format, size_t bytes_per_pixel) {
  const size_t stride = strideOf(format, bytes_per_pixel);
  const size_t needed =
      format.height == 0 ? 0 : stride * (format.height - 1) + format.width * bytes_per_pixel;
  if (bytesused < needed) {
    return Error::device(fourccName(format.pixelformat) + " " + std::to_string(format.width) + "x" +
                         std::to_string(format.height) + " frame has " + std::to_string(bytesused) +
                         " bytes, needs " + std::to_string(needed));
  }
  return Ok{};
}

uint8_t clampByte(double v) {
  return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

cv::Vec3b yuvToBgr(int y, int u, int v) {
  const double c = 1.164 * (y - 16);
  const double d = u - 128;
  const double e = v - 128;
  return cv::Vec3b(clampByte(c + 2.017 * d), clampByte(c - 0.392 * d - 0.813 * e),
                   clampByte(c + 1.596 * e));
}

}  // namespace

Result<cv::Mat> depthToMillimetres(const uint8_t* data, size_t bytesused, const PixFormat& format,
                                   double scale_mm) {
  if (format.pixelformat != kPixZ16 && format.pixelformat != kPixY16) {
    return Error::device("not a depth format: " + fourccName(format.pixelformat));
  }
  if (Status s = checkSize(bytesused, format, 2); !s) {
    return s.error();
  }
  const size_t stride = strideOf(format, 2);
  const int w = static_cast<int>(format.width);
  const int h = static_cast<int>(format.height);
  cv::Mat depth(h, w, CV_32FC1);
  for (int r = 0; r < h; ++r) {
    const uint8_t* row = data + static_cast<size_t>(r) * stride;
    auto* out = depth.ptr<float>(r);
    for (int c = 0; c < w; ++c) {
      const auto raw = static_cast<uint16_t>(row[2 * c] | row[2 * c + 1] << 8);
      out[c] = static_cast<float>(raw * scale_mm);
    }
  }
  return depth;
}

Result<cv::Mat> colorToBgr(const uint8_t* data, size_t bytesused, const PixFormat& format) {
  const int w = static_cast<int>(format.width);
  const int h = static_cast<int>(format.height);
  if (format.pixelformat == kPixMjpeg) {
    // Read in place, without a copy.
    Result<cv::Mat> decoded = decodeJpeg({data, bytesused}, JpegPixels::Bgr);
    if (!decoded) {
      return Error::device("MJPG frame of " + std::to_string(bytesused) +
                           " bytes does not decode: " + decoded.error().message);
    }
    cv::Mat bgr = std::move(decoded).value();
    if (bgr.cols != w || bgr.rows != h) {
      return Error::device("MJPG frame decodes to " + std::to_string(bgr.cols) + "x" +
                           std::to_string(bgr.rows) + ", the format is " + std::to_string(w) + "x" +
                           std::to_string(h));
    }
    return bgr;
  }
  if (format.pixelformat == kPixYuyv) {
    if (format.width % 2 != 0) {
      return Error::device("YUYV needs an even width, not " + std::to_string(w));
    }
    if (Status s = checkSize(bytesused, format, 2); !s) {
      return s.error();
    }
    const size_t stride = strideOf(format, 2);
    cv::Mat bgr(h, w, CV_8UC3);
    for (int r = 0; r < h; ++r) {
      const uint8_t* p = data + static_cast<size_t>(r) * stride;
      auto* out = bgr.ptr<cv::Vec3b>(r);
      for (int c = 0; c < w; c += 2, p += 4) {
        out[c] = yuvToBgr(p[0], p[1], p[3]);
        out[c + 1] = yuvToBgr(p[2], p[1], p[3]);
      }
    }
    return bgr;
  }
  if (format.pixelformat == kPixRgb24) {
    if (Status s = checkSize(bytesused, format, 3); !s) {
      return s.error();
    }
    const size_t stride = strideOf(format, 3);
    cv::Mat bgr(h, w, CV_8UC3);
    for (int r = 0; r < h; ++r) {
      const uint8_t* p = data + static_cast<size_t>(r) * stride;
      auto* out = bgr.ptr<cv::Vec3b>(r);
      for (int c = 0; c < w; ++c, p += 3) {
        out[c] = cv::Vec3b(p[2], p[1], p[0]);
      }
    }
    return bgr;
  }
  return Error::device("not a colour format: " + fourccName(format.pixelformat));
}

}  // namespace lenslet::hal::v4l2

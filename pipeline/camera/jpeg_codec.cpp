#include "pipeline/camera/jpeg_codec.h"

#include <memory>
#include <string>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <turbojpeg.h>

namespace lenslet {

namespace {

// OpenCV's own limit for a decoded image (CV_IO_MAX_IMAGE_PIXELS).
constexpr int64_t kMaxPixels = int64_t{1} << 30;

struct TjDestroy {
  void operator()(void* handle) const { tjDestroy(handle); }
};
using TjHandle = std::unique_ptr<void, TjDestroy>;

}  // namespace

bool isJpeg(std::span<const uint8_t> bytes) {
  return bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF;
}

Result<cv::Mat> decodeJpeg(std::span<const uint8_t> bytes, JpegPixels pixels) {
  const TjHandle handle(tjInitDecompress());
  if (!handle) {
    return Error::internal(std::string("libjpeg-turbo cannot start a decoder: ") + tjGetErrorStr());
  }
  const auto size = static_cast<unsigned long>(bytes.size());
  int width = 0, height = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(handle.get(), bytes.data(), size, &width, &height, &subsampling,
                          &colorspace) != 0) {
    return Error::io(fmt::format("damaged JPEG: {}", tjGetErrorStr2(handle.get())));
  }
  if (colorspace == TJCS_CMYK || colorspace == TJCS_YCCK) {
    return Error::io("CMYK JPEGs are not supported");
  }
  if (width <= 0 || height <= 0) {
    return Error::io("damaged JPEG: the image has no size");
  }
  if (int64_t{width} * height > kMaxPixels) {
    return Error::io(
        fmt::format("the JPEG declares {}x{} pixels, more than {}", width, height, kMaxPixels));
  }
  const bool grey = colorspace == TJCS_GRAY && pixels == JpegPixels::AsStored;
  cv::Mat image(height, width, grey ? CV_8UC1 : CV_8UC3);
  if (tjDecompress2(handle.get(), bytes.data(), size, image.data, width,
                    static_cast<int>(image.step), height, grey ? TJPF_GRAY : TJPF_BGR, 0) != 0 &&
      tjGetErrorCode(handle.get()) != TJERR_WARNING) {
    return Error::io(fmt::format("damaged JPEG: {}", tjGetErrorStr2(handle.get())));
  }
  return image;
}

Result<std::vector<uint8_t>> encodeJpeg(const cv::Mat& image, int quality) {
  if (image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    return Error::io(fmt::format(
        "a JPEG holds 8-bit images with 1, 3 or 4 channels, not this one (depth {}, {} channels)",
        image.depth(), image.channels()));
  }
  const TjHandle handle(tjInitCompress());
  if (!handle) {
    return Error::internal(std::string("libjpeg-turbo cannot start an encoder: ") +
                           tjGetErrorStr());
  }
  const bool grey = image.channels() == 1;
  const int format = grey ? TJPF_GRAY : image.channels() == 3 ? TJPF_BGR : TJPF_BGRX;
  unsigned char* out = nullptr;
  unsigned long out_size = 0;
  if (tjCompress2(handle.get(), image.data, image.cols, static_cast<int>(image.step), image.rows,
                  format, &out, &out_size, grey ? TJSAMP_GRAY : TJSAMP_420, quality,
                  TJFLAG_ACCURATEDCT) != 0) {
    tjFree(out);
    return Error::io(fmt::format("JPEG encoding failed: {}", tjGetErrorStr2(handle.get())));
  }
  std::vector<uint8_t> bytes(out, out + out_size);
  tjFree(out);
  return bytes;
}

}  // namespace lenslet

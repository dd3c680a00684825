#include "hal/kinect2/color_jpeg_decoder.h"

#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>
#include <turbojpeg.h>

#include "pipeline/kinect2/registration.h"

namespace lenslet::hal::kinect2 {

ColorJpegDecoder::ColorJpegDecoder() : handle_(tjInitDecompress()) {
  if (handle_ == nullptr) {
    throw std::runtime_error(std::string("libjpeg-turbo: ") + tjGetErrorStr());
  }
}

ColorJpegDecoder::~ColorJpegDecoder() {
  tjDestroy(handle_);
}

Result<cv::Mat> ColorJpegDecoder::decode(std::span<const uint8_t> jpeg, int eighths) {
  if (eighths < 1 || eighths > 8) {
    throw std::invalid_argument("ColorJpegDecoder::decode: eighths must be 1 .. 8");
  }
  int width = 0, height = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), &width,
                          &height, &subsampling, &colorspace) != 0) {
    return Error::device(std::string("colour JPEG header: ") + tjGetErrorStr2(handle_));
  }
  // The header's size is checked before the image is allocated: a few bytes
  // can declare 65535 x 65535 pixels.
  if (width != lenslet::kinect2::kColorWidth || height != lenslet::kinect2::kColorHeight) {
    return Error::device("colour JPEG is " + std::to_string(width) + "x" + std::to_string(height) +
                         ", expected the Kinect v2's " +
                         std::to_string(lenslet::kinect2::kColorWidth) + "x" +
                         std::to_string(lenslet::kinect2::kColorHeight));
  }
  // 1920 and 1080 are multiples of 8, so every k/8 size is exact (the size
  // tjDecompress2 picks for the requested width and height).
  const int scaled_width = width * eighths / 8, scaled_height = height * eighths / 8;
  cv::Mat image(scaled_height, scaled_width, CV_8UC3);
  if (tjDecompress2(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), image.data,
                    scaled_width, static_cast<int>(image.step), scaled_height, TJPF_BGR,
                    TJFLAG_FASTDCT) != 0) {
    return Error::device(std::string("colour JPEG: ") + tjGetErrorStr2(handle_));
  }
  cv::flip(image, image, 1);
  return image;
}

}  // namespace lenslet::hal::kinect2

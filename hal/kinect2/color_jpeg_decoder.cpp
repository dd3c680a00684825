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

Result<cv::Mat> ColorJpegDecoder::decode(std::span<const uint8_t> jpeg) {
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
  cv::Mat image(height, width, CV_8UC3);
  if (tjDecompress2(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), image.data,
                    width, static_cast<int>(image.step), height, TJPF_BGR, TJFLAG_FASTDCT) != 0) {
    return Error::device(std::string("colour JPEG: ") + tjGetErrorStr2(handle_));
  }
  cv::flip(image, image, 1);
  return image;
}

}  // namespace lenslet::hal::kinect2

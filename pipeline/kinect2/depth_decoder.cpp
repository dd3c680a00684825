#include "pipeline/kinect2/depth_decoder.h"

#include <stdexcept>

namespace lenslet::kinect2 {

int16_t measurementOfCode(uint16_t) {
  return 0;
}
uint16_t unpackSlot(std::span<const uint8_t>, int) {
  return 0;
}

DepthDecoder::DepthDecoder(const DepthCameraParams&, const P0Tables&, DepthDecoderOptions options,
                           double)
    : options_(options) {}

DecodedDepth DepthDecoder::decode(std::span<const uint8_t> raw_frame) const {
  if (raw_frame.size() != kRawDepthFrameBytes) {
    throw std::invalid_argument("DepthDecoder::decode: wrong raw frame size");
  }
  return {cv::Mat::zeros(kDepthHeight, kDepthWidth, CV_32FC1),
          cv::Mat::zeros(kDepthHeight, kDepthWidth, CV_32FC1)};
}

}  // namespace lenslet::kinect2

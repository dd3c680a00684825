#include "sim/kinect2_usb/raw_depth_encoder.h"

#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {

std::vector<uint8_t> encodeRawDepth(const cv::Mat&, const cv::Mat&, const DepthCameraParams&,
                                    const P0Tables&) {
  return std::vector<uint8_t>(kRawDepthFrameBytes, 0);
}

P0Tables syntheticP0Tables(uint64_t) {
  P0Tables t;
  for (auto& table : t.table)
    table.assign(kDepthWidth * kDepthHeight, 0);
  return t;
}

DepthCameraParams typicalDepthCameraParams() {
  return {365.5f, 365.5f, 261.0f, 204.0f, 0.09f, -0.27f, 0.0f, 0.0f, 0.10f};
}

ColorCameraParams typicalColorCameraParams() {
  return {};
}

}  // namespace lenslet::kinect2

#include "sim/kinect2_usb_double/recorded_session.h"

#include <utility>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/camera/jpeg_codec.h"
#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/raw_depth_encoder.h"
#include "pipeline/kinect2/raw_depth_layout.h"
#include "pipeline/kinect2/registration.h"

namespace lenslet::sim::kinect2_usb_double {

namespace k2 = lenslet::kinect2;

namespace {

// The smallest amplitude encoded: a pixel below the decoder's amplitude
// thresholds (kinect2/depth_model.h) would decode as invalid although the
// recording has its depth.
constexpr float kMinAmplitude = 60.0f;

}  // namespace

Result<Kinect2Content> recordedSessionContent(const cv::Mat& depth_mm, const cv::Mat& ir,
                                              const cv::Mat& colour_bgr, double frame_period_ms) {
  const cv::Size size(k2::kDepthWidth, k2::kDepthHeight);
  if (depth_mm.size() != size || depth_mm.type() != CV_32FC1) {
    return Error::configuration(
        fmt::format("recorded session: depth of {}x{} (type {}), not {}x{} "
                    "float millimetres",
                    depth_mm.cols, depth_mm.rows, depth_mm.type(), size.width, size.height));
  }
  if (ir.size() != size || (ir.type() != CV_16UC1 && ir.type() != CV_32FC1)) {
    return Error::configuration(
        fmt::format("recorded session: IR of {}x{} (type {}), not {}x{} 16-bit or float", ir.cols,
                    ir.rows, ir.type(), size.width, size.height));
  }
  if (colour_bgr.empty() || colour_bgr.type() != CV_8UC3) {
    return Error::configuration("recorded session: colour is not an 8-bit BGR image");
  }
  cv::Mat amplitude;
  ir.convertTo(amplitude, CV_32FC1);
  amplitude = cv::max(amplitude, kMinAmplitude);
  amplitude.setTo(0.0f, depth_mm <= 0.0f);

  const k2::DepthCameraParams depth_params = k2::typicalDepthCameraParams();
  const k2::P0Tables p0 = k2::syntheticP0Tables(3);
  Kinect2Content content;
  content.depth_params = k2::encodeDepthCameraParams(depth_params);
  content.p0_tables = k2::encodeP0Tables(p0);
  content.color_params = k2::encodeColorCameraParams(k2::typicalColorCameraParams());
  content.raw_depth = k2::encodeRawDepth(depth_mm, amplitude, depth_params, p0);
  cv::Mat full, mirrored;
  cv::resize(colour_bgr, full, cv::Size(k2::kColorWidth, k2::kColorHeight), 0, 0, cv::INTER_CUBIC);
  cv::flip(full, mirrored, 1);
  Result<std::vector<uint8_t>> jpeg = encodeJpeg(mirrored, 90);
  if (!jpeg) {
    return jpeg.error().within("recorded session");
  }
  content.jpeg = std::move(jpeg).value();
  content.frame_period_ms = frame_period_ms;
  return content;
}

}  // namespace lenslet::sim::kinect2_usb_double

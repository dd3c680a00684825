#include "tests/support/kinect2_usb_content.h"

#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "hal/kinect2/depth_stream_parser.h"
#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/raw_depth_encoder.h"

namespace lenslet::test {
namespace {

std::vector<uint8_t> seeded(size_t size, std::mt19937_64& rng) {
  std::vector<uint8_t> bytes(size);
  for (uint8_t& b : bytes) {
    b = static_cast<uint8_t>(rng());
  }
  return bytes;
}

}  // namespace

cv::Mat kinect2TestColour() {
  cv::Mat image(1080, 1920, CV_8UC3);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      image.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uint8_t>(x / 8), static_cast<uint8_t>(y / 5),
                    static_cast<uint8_t>(x < 960 ? 40 : 200));
    }
  }
  return image;
}

sim::kinect2_usb_double::Kinect2Content kinect2TestContent(uint64_t seed, const cv::Mat& colour) {
  std::mt19937_64 rng(seed);
  sim::kinect2_usb_double::Kinect2Content c;
  c.depth_params = seeded(92, rng);
  c.p0_tables = seeded(1'302'572 + 16, rng);
  c.color_params = seeded(12'981, rng);
  c.hardware_info = seeded(0x5C, rng);
  c.raw_depth = seeded(hal::kinect2::kRawFrameBytes, rng);
  const cv::Mat image = colour.empty() ? kinect2TestColour() : colour;
  cv::Mat mirrored;
  cv::flip(image, mirrored, 1);
  cv::imencode(".jpg", mirrored, c.jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  c.frame_period_ms = 5;
  return c;
}

Kinect2Scene kinect2TestScene() {
  namespace k2 = lenslet::kinect2;
  Kinect2Scene scene;
  scene.depth_mm = cv::Mat(424, 512, CV_32FC1, cv::Scalar(2000.0f));
  scene.depth_mm(cv::Rect(150, 120, 160, 140)).setTo(1400.0f);
  const cv::Mat amplitude(424, 512, CV_32FC1, cv::Scalar(1500.0f));
  const k2::DepthCameraParams depth = k2::typicalDepthCameraParams();
  const k2::P0Tables p0 = k2::syntheticP0Tables(3);
  scene.content = kinect2TestContent(11);
  scene.content.depth_params = k2::encodeDepthCameraParams(depth);
  scene.content.p0_tables = k2::encodeP0Tables(p0);
  scene.content.color_params = k2::encodeColorCameraParams(k2::typicalColorCameraParams());
  scene.content.raw_depth = k2::encodeRawDepth(scene.depth_mm, amplitude, depth, p0);
  scene.content.frame_period_ms = 33.333;
  return scene;
}

}  // namespace lenslet::test

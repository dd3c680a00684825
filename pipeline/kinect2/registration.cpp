#include "pipeline/kinect2/registration.h"

namespace lenslet::kinect2 {

Registration::Registration(const DepthCameraParams& depth, const ColorCameraParams& color)
    : depth_(depth), color_(color) {}

void Registration::apply(const cv::Mat& depth_mm, const cv::Mat&, cv::Mat& undistorted_depth_mm,
                         cv::Mat& registered_bgr) const {
  undistorted_depth_mm = depth_mm.clone();
  registered_bgr = cv::Mat::zeros(depth_mm.size(), CV_8UC3);
}

void Registration::colorPixelOfDevicePixel(int, int, float, float& u, float& v) const {
  u = v = 0;
}

CameraModel Registration::cameraModel() const {
  return {};
}

}  // namespace lenslet::kinect2

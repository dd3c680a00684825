#include "tests/support/synthetic_frames.h"

namespace lenslet::testing {

Intrinsics kinectLikeDepth() {
  Intrinsics k;
  k.width = 512;
  k.height = 424;
  k.fx = 365.0;
  k.fy = 365.0;
  k.cx = 255.5;
  k.cy = 211.5;
  return k;
}

RgbdFrame planeFrame(double z0_mm, const Texture& texture, const Intrinsics& depth,
                     const Intrinsics& color) {
  RgbdFrame frame;
  frame.camera.depth = depth;
  frame.camera.color = color;
  frame.depth_mm = cv::Mat(depth.height, depth.width, CV_32FC1, cv::Scalar(z0_mm));
  frame.color = cv::Mat(color.height, color.width, CV_8UC3);
  for (int v = 0; v < color.height; ++v) {
    for (int u = 0; u < color.width; ++u) {
      const Vec3 r = color.unprojectRay({double(u), double(v)});
      frame.color.at<cv::Vec3b>(v, u) = texture(r.x * z0_mm, r.y * z0_mm);
    }
  }
  return frame;
}

RgbdFrame heightFieldFrame(const std::function<double(double, double)>& height,
                           const Texture& texture, const Intrinsics& camera) {
  RgbdFrame frame;
  frame.camera.depth = camera;
  frame.camera.color = camera;
  frame.depth_mm = cv::Mat(camera.height, camera.width, CV_32FC1);
  frame.color = cv::Mat(camera.height, camera.width, CV_8UC3);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Vec3 r = camera.unprojectRay({double(u), double(v)});
      double z = height(0, 0);
      for (int it = 0; it < 15; ++it) {  // converges fast: the surfaces are gentle
        z = height(r.x * z, r.y * z);
      }
      frame.depth_mm.at<float>(v, u) = static_cast<float>(z);
      frame.color.at<cv::Vec3b>(v, u) = texture(r.x * z, r.y * z);
    }
  }
  return frame;
}

}  // namespace lenslet::testing

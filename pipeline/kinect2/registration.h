#pragma once
// Depth -> colour registration of the Kinect v2 (docs/spec/kinect2-usb.md §6): the
// polynomial model of the device's colour parameters, nearest-neighbour
// undistortion of the depth image and a z-buffer that blacks out colour seen
// only by the depth camera (occluded from the colour camera).
//
// The public images are un-mirrored (as an ordinary camera sees the scene);
// internally the device's parameters are applied in the device's own,
// mirrored coordinates: un-mirrored column x is device column 511 - x, and
// colour column u is device colour column 1919 - u.
//
// Differences from libfreenect2: a colour column outside 0..1919 maps to no
// colour (libfreenect2 lets it wrap into the neighbouring row), and the
// z-buffer window is clipped at the image's left and right edges.

#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/camera/camera_model.h"
#include "pipeline/kinect2/device_params.h"

namespace lenslet::kinect2 {

inline constexpr int kColorWidth = 1920;
inline constexpr int kColorHeight = 1080;

class Registration {
 public:
  Registration(const DepthCameraParams& depth, const ColorCameraParams& color);

  // depth_mm: a DecodedDepth's depth (CV_32FC1 424x512, un-mirrored);
  // color_bgr: CV_8UC3, un-mirrored, 1920x1080 or the same decoded at k/8
  // (k = 1 .. 8; sampled at the pixel holding the full-resolution one).
  // Outputs the undistorted depth (CV_32FC1 424x512) and the colour
  // registered to it (CV_8UC3 424x512, black where none); with `occluded`,
  // also CV_8UC1 424x512, 1 where the colour camera sees a nearer surface at
  // the depth pixel's colour pixel. Throws std::invalid_argument on other
  // sizes or types.
  void apply(const cv::Mat& depth_mm, const cv::Mat& color_bgr, cv::Mat& undistorted_depth_mm,
             cv::Mat& registered_bgr, cv::Mat* occluded = nullptr) const;

  // Device-coordinate colour pixel (unrounded, 6.2) of undistorted device
  // depth pixel (x, y) at depth z_mm > 0.
  void colorPixelOfDevicePixel(int x, int y, float z_mm, float& u, float& v) const;

  // Intrinsics of the undistorted, un-mirrored depth image (no distortion);
  // colour registered to depth (same intrinsics, identity extrinsics).
  CameraModel cameraModel() const;

 private:
  DepthCameraParams depth_;
  ColorCameraParams color_;
  std::vector<int> sample_index_;  // per undistorted device pixel: distorted device index or -1
  std::vector<float> rx_;          // per pixel: r_x of 6.1
  std::vector<float> ry_;          // per pixel: r_y of 6.1 (the colour row)
};

}  // namespace lenslet::kinect2

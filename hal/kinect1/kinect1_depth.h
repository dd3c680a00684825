#pragma once
// Kinect v1 depth in millimetres, registered to the 640x480 colour image.
//
// libfreenect normally does this itself (FREENECT_DEPTH_REGISTERED: uint16
// millimetres, 0 = no depth, already in the colour camera's pixels, using the
// calibration stored in the device). A libfreenect that offers only raw
// 11-bit disparity (fakenect, libfreenect's replay library, in 0.5) gets the
// same result here in software: disparity to millimetres with the widely
// used Kinect v1 fit z = 123.6 mm * tan(raw / 2842.5 + 1.1863), then every
// depth pixel is moved into the colour image through the camera model
// (nearest colour pixel, the nearer surface wins where two land together).
// The software path is an approximation (typical, not per-device,
// calibration); it exists so that replays exercise the whole backend.
//
// The typical model (defaultKinect1Model): colour camera 640x480 with
// fx = fy = 525, cx = 319.5, cy = 239.5 (the common Kinect v1 RGB default);
// IR (depth) camera 640x480 with fx = fy = 580, cx = 319.5, cy = 239.5; the
// colour camera 25 mm along +x from the IR camera, no rotation. No
// distortion. Real units differ by a few per cent; a camera file is better.

#include <cstdint>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/camera_model.h"

namespace lenslet::hal::kinect1 {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr uint16_t kRawNoDepth = 2047;    // the 11-bit "no reading" value
constexpr float kMaxDepthMm = 10'000.0f;  // libfreenect's registered-mode limit

// 0 for no depth (2047, or a value outside 0 .. 10 m).
float rawDisparityToMm(uint16_t raw);
// The inverse (nearest raw value), for recordings; kRawNoDepth for mm <= 0.
uint16_t mmToRawDisparity(double mm);

// 640x480 host-order uint16 millimetres (FREENECT_DEPTH_REGISTERED) to
// CV_32FC1. `data` need not be aligned.
cv::Mat registeredToMm(const void* data);
// 640x480 host-order raw 11-bit disparity to CV_32FC1 millimetres in the
// depth camera. `data` need not be aligned.
cv::Mat rawToMm(const void* data);

// Depth in the depth camera (model.depth size, CV_32FC1 mm) to depth in the
// colour camera's pixels (model.color size); 0 where nothing lands.
cv::Mat registerToColor(const cv::Mat& depth_mm, const CameraModel& model);

CameraModel defaultKinect1Model();
// The model of a registered frame: both cameras are the colour camera.
CameraModel registeredModel(const CameraModel& model);

}  // namespace lenslet::hal::kinect1

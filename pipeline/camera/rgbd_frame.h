#pragma once
// One RGB-D capture: depth at the depth camera's resolution, colour at the
// colour camera's own (possibly higher) resolution, and the model that relates
// them.

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/camera_model.h"

namespace lenslet {

struct RgbdFrame {
  cv::Mat depth_mm;  // CV_32FC1, depth.height x depth.width, millimetres; 0 = no depth
  cv::Mat color;     // CV_8UC3 in OpenCV's BGR order, color.height x color.width
  CameraModel camera;
  uint64_t sequence = 0;
  int64_t timestamp_ns = 0;
  // The colour image exactly as the camera sent it (the Kinect v2's
  // 1920x1080 JPEG) when `color` was derived from it (decoded and
  // registered); null otherwise. Shared so that copies of frames stay cheap.
  std::shared_ptr<const std::vector<uint8_t>> color_as_sent;
};

}  // namespace lenslet

#pragma once
// One RGB-D capture: depth at the depth camera's resolution, colour at the
// colour camera's own (possibly higher) resolution, and the model that relates
// them.

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/camera_model.h"
#include "pipeline/camera/color_projection.h"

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
  // The colour camera's own image when `color` was registered down from it
  // (the Kinect v2's decoded JPEG, at the decode's scale), for polygon
  // shading at the colour camera's resolution: fine_color_projection maps a
  // depth-camera point into it, fine_color_occluded (CV_8UC1, depth-sized,
  // 1 = the colour camera sees a nearer surface there) hides what it cannot
  // see. Empty otherwise; shading then samples `color` through `camera`.
  // Everything else (points, recordings, the status panel) uses `color`.
  cv::Mat fine_color;
  std::shared_ptr<const ColorProjection> fine_color_projection;
  cv::Mat fine_color_occluded;
};

}  // namespace lenslet

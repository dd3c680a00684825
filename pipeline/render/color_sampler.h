#pragma once
// Colour of a display-space surface point: back to the depth camera's frame,
// into the colour camera (extrinsics, intrinsics, distortion), then a bilinear
// sample at the colour camera's full resolution.

#include <array>
#include <cstdint>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/camera_model.h"
#include "pipeline/optics/display_mapping.h"

namespace lenslet {

using Bgr = std::array<uint8_t, 3>;

// Bilinear sample of a CV_8UC3 image at continuous pixel coordinates (pixel
// centres at integers). nullopt outside the image's sampled area.
std::optional<Bgr> sampleBilinear(const cv::Mat& image, double u, double v);

class ColorSampler {
 public:
  ColorSampler(const CameraModel& camera, const cv::Mat& color, const DisplayMapping& map)
      : camera_(camera), color_(color), map_(map) {}

  std::optional<Bgr> atDisplayPoint(const Vec3& display_mm) const;
  std::optional<Bgr> atCameraPoint(const Vec3& camera_mm) const;

 private:
  const CameraModel& camera_;
  const cv::Mat& color_;
  DisplayMapping map_;
};

}  // namespace lenslet

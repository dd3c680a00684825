#pragma once
// Where a depth-camera point lands in a colour image: the interface shading
// needs, so that a sensor whose colour model is not CameraModel's pinhole pair
// (the Kinect v2's polynomial registration, pipeline/kinect2/color_model.h)
// can be sampled at the colour camera's own resolution.

#include <optional>

#include "pipeline/camera/camera_model.h"

namespace lenslet {

class ColorProjection {
 public:
  virtual ~ColorProjection() = default;
  // Colour pixel (pixel centres at integers) of a depth-camera-frame point in
  // mm; nullopt where the model has none (behind the camera). Points outside
  // the image still get their coordinates: the sampler decides.
  // Runs on: any thread (const, no state).
  virtual std::optional<PixelCoord> colorPixelOf(const Vec3& depth_point_mm) const = 0;
};

// CameraModel's extrinsics, intrinsics and distortion.
class PinholeColorProjection final : public ColorProjection {
 public:
  explicit PinholeColorProjection(const CameraModel& camera) : camera_(camera) {}
  std::optional<PixelCoord> colorPixelOf(const Vec3& depth_point_mm) const override {
    return camera_.colorPixelOf(depth_point_mm);
  }

 private:
  const CameraModel& camera_;
};

}  // namespace lenslet

#pragma once
// The Kinect v2's colour camera as the device's own calibration describes it
// (docs/spec/kinect2-usb.md §6): a polynomial in the undistorted depth pixel
// plus a parallax term in 1/z, not a pinhole pair. The same formula as
// Registration, evaluated at any depth-camera point (a mesh vertex between
// pixel centres, an outline vertex half a pixel out), unrounded, un-mirrored,
// in the pixels of the colour image decoded at `scale` (k/8 of 1920 x 1080).

#include "pipeline/camera/color_projection.h"
#include "pipeline/kinect2/device_params.h"

namespace lenslet::kinect2 {

class ColorModel final : public ColorProjection {
 public:
  // scale: the decoded colour image's size over 1920 x 1080, (0, 1].
  // Throws std::invalid_argument otherwise.
  ColorModel(const DepthCameraParams& depth, const ColorCameraParams& color, double scale = 1.0);

  // depth_point_mm: the frame of Registration::cameraModel() (undistorted,
  // un-mirrored depth image). nullopt for z <= 0.
  std::optional<PixelCoord> colorPixelOf(const Vec3& depth_point_mm) const override;

  double scale() const { return scale_; }
  // Colour pixels (at full resolution) per depth pixel across the image
  // centre: the polynomial's linear term in x (about 2.96 on a real unit).
  double colorPixelsPerDepthPixel() const;

 private:
  DepthCameraParams depth_;
  ColorCameraParams color_;
  double scale_;
};

}  // namespace lenslet::kinect2

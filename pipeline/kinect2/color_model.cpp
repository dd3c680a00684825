#include "pipeline/kinect2/color_model.h"

#include <cmath>
#include <stdexcept>

#include "pipeline/kinect2/raw_depth_layout.h"
#include "pipeline/kinect2/registration.h"

namespace lenslet::kinect2 {
namespace {

// Registration's constants ("depth_q", "color_q" of §6).
constexpr double kDepthQ = 0.01;
constexpr double kColorQ = 0.002199;

// x^3, y^3, x^2y, xy^2, x^2, y^2, xy, x, y, 1, in the response's order.
double polynomial(const std::array<float, 10>& c, double x, double y) {
  return ((c[0] * x + c[2] * y + c[4]) * x + c[6] * y + c[7]) * x +
         ((c[1] * y + c[3] * x + c[5]) * y + c[8]) * y + c[9];
}

}  // namespace

ColorModel::ColorModel(const DepthCameraParams& depth, const ColorCameraParams& color, double scale)
    : depth_(depth), color_(color), scale_(scale) {
  if (!(scale > 0.0 && scale <= 1.0)) {
    throw std::invalid_argument("kinect2::ColorModel: scale must be in (0, 1]");
  }
}

std::optional<PixelCoord> ColorModel::colorPixelOf(const Vec3& p) const {
  if (!(p.z > 0.0)) {
    return std::nullopt;
  }
  // The undistorted depth pixel in the device's mirrored columns
  // (Registration::cameraModel() has cx' = 511 - cx).
  const double x_unmirrored = depth_.fx * p.x / p.z + (double(kDepthWidth - 1) - depth_.cx);
  const double x = double(kDepthWidth - 1) - x_unmirrored;
  const double y = depth_.fy * p.y / p.z + depth_.cy;
  const double mx = (x - depth_.cx) * kDepthQ, my = (y - depth_.cy) * kDepthQ;
  const double rx =
      polynomial(color_.mx, mx, my) / (color_.color_f * kColorQ) - color_.shift_m / color_.shift_d;
  const double device_u = (rx + color_.shift_m / p.z) * color_.color_f + color_.color_cx;
  const double v = polynomial(color_.my, mx, my) / kColorQ + color_.color_cy;
  const double u = double(kColorWidth - 1) - device_u;
  // Pixel centres at integers: the image edge (-0.5) stays where it is.
  return PixelCoord{(u + 0.5) * scale_ - 0.5, (v + 0.5) * scale_ - 0.5};
}

double ColorModel::colorPixelsPerDepthPixel() const {
  return std::abs(double(color_.mx[7])) * kDepthQ / kColorQ;
}

}  // namespace lenslet::kinect2

#include "pipeline/kinect2/color_scale.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lenslet::kinect2 {

int colorScaleEighths(double reconstructed_per_depth_pixel, double color_px_per_depth_px) {
  if (!(reconstructed_per_depth_pixel > 0 && color_px_per_depth_px > 0)) {
    throw std::invalid_argument("colorScaleEighths: both arguments must be positive");
  }
  const double needed = reconstructed_per_depth_pixel / color_px_per_depth_px;
  // A hair of tolerance so that an exact eighth is not rounded up by float noise.
  const int k = static_cast<int>(std::ceil(8.0 * needed - 1e-9));
  return std::clamp(k, 1, 8);
}

}  // namespace lenslet::kinect2

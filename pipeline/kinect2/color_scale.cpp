#include "pipeline/kinect2/color_scale.h"

#include <stdexcept>

namespace lenslet::kinect2 {

int colorScaleEighths(double reconstructed_per_depth_pixel, double color_px_per_depth_px) {
  if (!(reconstructed_per_depth_pixel > 0 && color_px_per_depth_px > 0)) {
    throw std::invalid_argument("colorScaleEighths: both arguments must be positive");
  }
  const double needed = reconstructed_per_depth_pixel / color_px_per_depth_px;
  // Of libjpeg-turbo's factors only 1/8, 1/4 and 1/2 decode faster than the
  // full size (its SIMD IDCTs); 3/8 and 6/8 measured slower than 8/8
  // (docs/PERFORMANCE.md). A hair of tolerance keeps an exact factor exact.
  for (const int k : {1, 2, 4}) {
    if (8.0 * needed <= k + 1e-9) {
      return k;
    }
  }
  return 8;
}

}  // namespace lenslet::kinect2

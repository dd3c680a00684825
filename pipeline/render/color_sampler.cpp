#include "pipeline/render/color_sampler.h"

#include <cmath>

namespace lenslet {

std::optional<Bgr> sampleBilinear(const cv::Mat& image, double u, double v) {
  // Half a pixel beyond the outermost centres still belongs to the image;
  // clamp there instead of reading outside.
  if (!(u >= -0.5 && v >= -0.5 && u <= image.cols - 0.5 && v <= image.rows - 0.5)) {
    return std::nullopt;
  }
  const double uc = std::clamp(u, 0.0, image.cols - 1.0);
  const double vc = std::clamp(v, 0.0, image.rows - 1.0);
  const int u0 = std::min(static_cast<int>(uc), image.cols - 1);
  const int v0 = std::min(static_cast<int>(vc), image.rows - 1);
  const int u1 = std::min(u0 + 1, image.cols - 1);
  const int v1 = std::min(v0 + 1, image.rows - 1);
  const double fu = uc - u0;
  const double fv = vc - v0;
  const uint8_t* r0 = image.ptr<uint8_t>(v0);
  const uint8_t* r1 = image.ptr<uint8_t>(v1);
  Bgr out{};
  for (int c = 0; c < 3; ++c) {
    const double top = r0[3 * u0 + c] * (1 - fu) + r0[3 * u1 + c] * fu;
    const double bottom = r1[3 * u0 + c] * (1 - fu) + r1[3 * u1 + c] * fu;
    out[static_cast<size_t>(c)] = static_cast<uint8_t>(std::lround(top * (1 - fv) + bottom * fv));
  }
  return out;
}

std::optional<Bgr> ColorSampler::atCameraPoint(const Vec3& camera_mm) const {
  auto pixel = camera_.colorPixelOf(camera_mm);
  if (!pixel) {
    return std::nullopt;
  }
  return sampleBilinear(color_, pixel->u, pixel->v);
}

std::optional<Bgr> ColorSampler::atDisplayPoint(const Vec3& display_mm) const {
  return atCameraPoint(map_.toCamera(display_mm));
}

}  // namespace lenslet

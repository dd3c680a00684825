#include "pipeline/mesh/depth_discontinuity.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lenslet {

namespace {

// The fit's coefficients (mm, z in m).
constexpr double kA0 = 1.5, kA1 = -0.5, kA2 = 0.3, kA3 = 0.1;
constexpr double kMaxTheta = 85.0 * std::numbers::pi / 180.0;  // the angle term's pole is at 90

double angleTerm(double theta) {
  const double t = std::min(std::abs(theta), kMaxTheta);
  const double r = t / (0.5 * std::numbers::pi - t);
  return r * r;
}

double sigmaMm(double z_mm, double angle_term) {
  const double z = z_mm * 1e-3;
  return std::max(0.0, kA0 + kA1 * z + kA2 * z * z + kA3 * std::pow(z, 1.5) * angle_term);
}

}  // namespace

double kinect2AxialSigmaMm(double z_mm, double theta_rad) {
  return sigmaMm(z_mm, angleTerm(theta_rad));
}

DepthDiscontinuityRule::DepthDiscontinuityRule(const MeshSpec& spec) {
  if (!(spec.max_incidence_deg > 0.0 && spec.max_incidence_deg <= 89.0) ||
      !(spec.noise_sigmas >= 0.0)) {
    throw std::invalid_argument(
        "DepthDiscontinuityRule: max_incidence_deg in (0, 89], noise_sigmas >= 0");
  }
  const double theta = spec.max_incidence_deg * std::numbers::pi / 180.0;
  slope_ = std::tan(theta);
  noise_gain_ = spec.noise_sigmas * std::numbers::sqrt2;
  angle_term_ = angleTerm(theta);
}

double DepthDiscontinuityRule::limitMm(double z_mm, double spacing) const {
  return z_mm * spacing * slope_ + noise_gain_ * sigmaMm(z_mm, angle_term_);
}

}  // namespace lenslet

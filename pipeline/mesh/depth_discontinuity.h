#pragma once
// Where a depth image has a real discontinuity, by the Kinect v2's noise
// model (docs/spec/kinect2-noise.md) instead of a fixed ratio. Two
// neighbouring readings z_a, z_b whose rays are `spacing` apart (lateral mm
// per mm of depth) can belong to one continuous surface when
//
//   |z_a - z_b| <= z spacing tan(theta_max) + k sqrt(2) sigma(z, theta_max)
//
// with z their mean depth: the first term is the step of a surface seen at
// the steepest incidence the camera still measures, the second the noise of
// the difference of two readings at that angle, where it is largest. Both
// grow with depth, the noise faster than linearly.

#include "pipeline/mesh/mesh_spec.h"

namespace lenslet {

// sigma_z (mm) of a Kinect v2 reading at depth z_mm and incidence theta_rad
// (Fankhauser et al.'s fit; theta clamped below 85 degrees).
double kinect2AxialSigmaMm(double z_mm, double theta_rad);

class DepthDiscontinuityRule {
 public:
  // Throws std::invalid_argument for an angle outside (0, 89] degrees or
  // negative sigmas.
  explicit DepthDiscontinuityRule(const MeshSpec& spec);

  // The largest difference (mm) one surface can give at mean depth z_mm.
  double limitMm(double z_mm, double spacing) const;
  bool continuous(double za_mm, double zb_mm, double spacing) const {
    const double d = za_mm > zb_mm ? za_mm - zb_mm : zb_mm - za_mm;
    return d <= limitMm(0.5 * (za_mm + zb_mm), spacing);
  }

 private:
  double slope_;       // tan(theta_max)
  double noise_gain_;  // k sqrt(2)
  double angle_term_;  // (theta / (pi/2 - theta))^2 at theta_max
};

}  // namespace lenslet

#pragma once
// The constants and per-pixel geometry of the Kinect v2 depth model (docs/spec/kinect2-usb.md
// §5.1, 5.2, 5.6), shared by the decoder and by the simulated
// device's encoder so both run the same model.

#include <vector>

#include "pipeline/kinect2/device_params.h"

namespace lenslet::kinect2::model {

inline constexpr float kAbMultiplier = 0.6666667f;
inline constexpr float kAbMultiplierPerFrq[3] = {1.322581f, 1.0f, 1.612903f};
inline constexpr float kAbOutputMultiplier = 16.0f;
inline constexpr float kPhaseStepRad[3] = {0.0f, 2.094395f, 4.18879f};
inline constexpr float kUnambiguousDistMm = 2083.333f;
inline constexpr float kIndividualAbThreshold = 3.0f;
inline constexpr float kAbThreshold = 10.0f;
// Emitter-to-centre offset term of 5.6 (2L = 90 mm).
inline constexpr float kEmitterTerm = 90.0f;

// The x/z tables of 5.1 for table column i and row j (row-major, 512 x 424):
// x = 8192 * x_u, z = 2083.333 / sqrt(x_u^2 + y_u^2 + 1), (x_u, y_u) the
// undistorted normalised coordinates of pixel centre (i + 0.5, j + 0.5).
struct XZTables {
  std::vector<float> x, z;
  int unconverged = 0;  // pixels whose Newton undistortion did not converge
};
XZTables computeXZTables(const DepthCameraParams& params);

// 5.6: unwrapped phase (in units of 2083.333 mm) -> depth in mm, with the
// emitter-offset correction.
// Branch-free so that the decoder's loop vectorises.
[[gnu::always_inline]] inline float depthOfPhase(float phase, float xtable, float ztable) {
  const float z_lin = ztable * phase;
  const float d = 2.0f * kUnambiguousDistMm * phase;
  const float d2 = d * d > 1e-30f ? d * d : 1e-30f;
  const float kappa = xtable * kEmitterTerm / (d2 * 8192.0f);
  const float z_fit = z_lin / (1.0f - z_lin * kappa);
  const bool fit = (z_lin > 0.0f) & (d > 0.0f);
  return fit ? (z_fit < 0.0f ? 0.0f : z_fit) : z_lin;
}

}  // namespace lenslet::kinect2::model

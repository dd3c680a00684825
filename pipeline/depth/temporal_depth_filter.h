#pragma once
// Per-pixel temporal filtering of a depth stream, so that a still visitor
// gives a still picture while a moving one stays sharp.
//
// Each pixel runs an alpha-beta tracker (position and velocity, the steady
// state of a constant-velocity Kalman filter), which follows a steady motion
// without lag. What counts as noise comes from the Kinect v2's axial noise,
// sigma(z) = 1.5 - 0.5 z + 0.3 z^2 mm (z in m; docs/spec/kinect2-noise.md):
// a measurement further than `gate_sigmas` sigma from the prediction is an
// outlier. One frame of patience tells the two kinds apart: a lone outlier
// (a flying pixel at a silhouette, a one-frame dropout) is not shown, the
// pixel keeps its track; a second outlier that agrees with the first (the
// same new depth, the same stride of a steady motion, or no depth twice) is
// real change, and the pixel jumps to it with the velocity of the two, so a
// moving visitor is shown at most one frame late and then tracked. A third
// outlier in a row is taken as change whatever it is.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace lenslet {

struct TemporalFilterSpec {
  bool enabled = true;
  // Position gain: 1 = no filtering; smaller = stiller but slower to settle.
  // The velocity gain follows as alpha^2 / (2 - alpha) (critically damped).
  double alpha = 0.15;
  // Change beyond this many noise sigmas resets a pixel.
  double gate_sigmas = 3.0;
  // Scales the noise model, for a camera noisier (> 1) or quieter than a
  // Kinect v2 indoors.
  double noise_scale = 1.0;
};

// The Kinect v2 axial noise at `depth_mm`, in mm (never below 1 mm, the
// output's quantisation step).
float kinect2AxialNoiseMm(float depth_mm);

class TemporalDepthFilter {
 public:
  explicit TemporalDepthFilter(const TemporalFilterSpec& spec);

  // Filters one frame: `depth_mm` (CV_32FC1, mm, 0 = no depth) in, the
  // filtered depth out (same size; 0 where the input has none). A frame of
  // another size starts afresh. With the filter disabled, a copy.
  cv::Mat apply(const cv::Mat& depth_mm);

  // Forgets the history (e.g. a new scene or configuration).
  void reset();

  // Pixels that jumped to new depth in the last frame (confirmed change or
  // no history), for diagnostics.
  size_t lastResets() const { return last_resets_; }

 private:
  TemporalFilterSpec spec_;
  double beta_ = 0;
  cv::Size size_;
  std::vector<float> position_;  // mm; 0 = no history
  std::vector<float> velocity_;  // mm per frame
  std::vector<float> outlier_;   // the last frame's outlier (mm; 0 = none, -1 = no depth)
  std::vector<uint8_t> misses_;  // outliers in a row, up to 2
  size_t last_resets_ = 0;
};

}  // namespace lenslet

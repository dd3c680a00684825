#pragma once
// Per-pixel temporal filtering of a depth stream, so that a still visitor
// gives a still picture while a moving one stays sharp.
//
// Each pixel runs an alpha-beta tracker (position and velocity, the steady
// state of a constant-velocity Kalman filter), which follows a steady motion
// without lag. What counts as noise comes from the Kinect v2's axial noise,
// sigma(z) = 1.5 - 0.5 z + 0.3 z^2 mm (z in m; docs/spec/kinect2-noise.md):
// a measurement further than `gate_sigmas` sigma from the prediction is an
// outlier, and the pixel keeps showing its track.
//
// An outlier becomes the pixel's new depth only when it is confirmed as real
// change, which flying pixels at silhouettes (a new mixture of the two
// surfaces every frame, often invalid) almost never are:
// - it persists: the next frame's outlier agrees with it (the same new depth,
//   the same stride of a steady motion, or no depth twice), and
// - it is coherent in space: enough neighbours measure the same surface
//   (depths within the noise and the slope of a surface) or, for no depth,
//   enough neighbours have none either. Real change moves regions, a
//   mixture at a silhouette matches neither side.
// Then the pixel jumps to it (with the velocity of the two), so a moving
// visitor is shown at most one frame late and then tracked. An outlier that
// agrees over three frames in a row is taken even without neighbours (a thin
// structure, a lone lasting hole). A pixel that shows no depth takes a new
// depth when two frames in a row are coherent. Everything else is held: a
// pixel that toggles between valid and invalid, or draws a new wild value
// each frame, keeps what it showed.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace lenslet {

struct TemporalFilterSpec {
  bool enabled = true;
  // Position gain: 1 = no filtering; smaller = stiller but slower to settle.
  // The velocity gain follows as alpha^2 / (2 - alpha) (critically damped).
  double alpha = 0.15;
  // Change beyond this many noise sigmas is an outlier.
  double gate_sigmas = 3.0;
  // Scales the noise model, for a camera noisier (> 1) or quieter than a
  // Kinect v2 indoors.
  double noise_scale = 1.0;
  // How far a neighbour on the same surface may lie, as a fraction of the
  // depth, beyond the noise: 0.01 fits a surface at about 75 degrees to the
  // view with the Kinect v2's 0.14 degree depth pixels.
  double neighbour_slope = 0.01;
  // Of the 8 neighbours, how many must measure the new depth (or no depth)
  // for a change to be coherent. A silhouette's band of mixed pixels is one
  // or two pixels wide, so "no depth" asks for more.
  int min_depth_support = 2;
  int min_hole_support = 4;
};

// The Kinect v2 axial noise at `depth_mm`, in mm (never below 1 mm, the
// output's quantisation step).
float kinect2AxialNoiseMm(float depth_mm);

class TemporalDepthFilter {
 public:
  // Throws std::invalid_argument for a spec outside its documented range.
  explicit TemporalDepthFilter(const TemporalFilterSpec& spec);

  // Filters one frame: `depth_mm` (CV_32FC1, mm, 0 = no depth) in, the
  // filtered depth out (same size; 0 where the pixel shows no depth). The
  // first frame, or one of another size, is shown as it is. With the filter
  // disabled, a copy.
  cv::Mat apply(const cv::Mat& depth_mm);

  // Forgets the history (e.g. a new scene or configuration).
  void reset();

  // Pixels that jumped to new depth (or to none) in the last frame, for
  // diagnostics.
  size_t lastResets() const { return last_resets_; }

 private:
  // The last unconfirmed outlier of a pixel.
  struct Pending {
    float depth = 0;        // mm; kNone = none, kNoDepth = no depth
    float stride = 0;       // mm: depth minus the outlier (or track) before it
    uint8_t agreeing = 0;   // outliers in a row that agreed with the one before
    bool coherent = false;  // whether its neighbours measured it too
  };

  TemporalFilterSpec spec_;
  double beta_ = 0;
  cv::Size size_;
  std::vector<float> position_;  // mm; 0 = shows no depth
  std::vector<float> velocity_;  // mm per frame
  std::vector<Pending> pending_;
  std::vector<uint8_t> misses_;  // outliers in a row, up to 2
  size_t last_resets_ = 0;
};

}  // namespace lenslet

#pragma once
// A simulated Kinect v2: depth (512 x 424, Z along the optical axis in mm,
// 0 = no depth) and colour (1920 x 1080 BGR) frames of a synthetic world,
// ray-traced through a real unit's calibration (intrinsics, distortion,
// depth-to-colour rotation and translation), with the noise and artefact
// model of docs/spec/kinect2-noise.md (axial noise, flying pixels, invalid
// pixels, and the order of the effects):
//
//  1. Ground truth per depth pixel: the ray unprojectRay(u, v) (distortion
//     inverted) from the depth camera's centre; Z, the incidence angle theta
//     (between the surface normal and the ray), the range r and an IR albedo
//     rho = ir_albedo_min + (1 - ir_albedo_min) * luma(texture colour).
//  2. Flying pixels (random): a pixel whose 3x3 neighbourhood (pixels with a
//     return) spans more than flying_jump_mm gets Z = w Z_fg + (1 - w) Z_bg,
//     w ~ U(0, 1), Z_fg / Z_bg the neighbourhood's nearest / farthest depth.
//  3. Axial noise (random): Z += sigma_z N(0, 1) with
//     sigma_z(z, theta) = a0 + a1 z + a2 z^2 + a3 z^1.5 theta^2 / (pi/2 - theta)^2
//     (mm; z in m), theta clamped to angle_term_max_deg in the angle term.
//     Plus depth_offset_mm (systematic).
//  4. Invalidation (deterministic rules): libfreenect2's stage-2 edge filter
//     (Z - min_nbr > 50 mm and max_nbr - Z > 30 mm and max_nbr - min_nbr >
//     100 mm; the IR-variation condition is taken as met), optionally the
//     stage-1 jump filter, grazing incidence (theta > max_incidence_deg) and
//     low amplitude (rho cos(theta) / (r / 1 m)^2 < min_amplitude).
//  5. Quantisation to 1 mm (with noise), then the range clip: Z outside
//     [min_depth_mm, max_depth_mm] -> 0.
//  6. Colour: each colour pixel's ray from the colour camera's centre, in the
//     depth frame (Xd = R^T (Xc - t)), the texture colour at the hit (misses
//     give color_miss_bgr), plus Gaussian sensor noise of color_noise_dn per
//     channel (random; drawn from a 65536-entry quantile table, so its tails
//     end at 4.3 sigma).
//
// `noise` is the master switch of everything marked random, of quantisation
// and of the offset: with noise = false, every valid depth is the exact
// geometry rounded to float and the colour is the exact texture colour. Each
// effect also has its own toggle.
//
// Every random number is a pure function of (seed, sequence, pixel index,
// stream) (counter_random.h), so frames are the same bit for bit for any
// thread count and scheduling.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/camera_model.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"
#include "pipeline/render/thread_pool.h"
#include "sim/world/scene_description.h"
#include "sim/world/world_tracer.h"

namespace lenslet::sim {

struct Kinect2SimSpec {
  CameraModel camera;
  bool noise = true;  // master switch (see above)
  uint64_t seed = 1;

  // Depth: random effects and quantisation (need noise).
  bool axial_noise = true;
  double axial_a0 = 1.5, axial_a1 = -0.5, axial_a2 = 0.3, axial_a3 = 0.1;  // Fankhauser 2015
  double angle_term_max_deg = 80.0;
  bool flying_pixels = true;
  double flying_jump_mm = 40.0;
  bool quantize_1mm = true;
  double depth_offset_mm = 0.0;  // systematic offset (iai_kinect2 measured ~ -13 to +24 mm)

  // Depth: deterministic invalidation rules.
  bool edge_filter = true;  // libfreenect2 stage 2
  double edge_below_mm = 50.0, edge_above_mm = 30.0, edge_span_mm = 100.0;
  bool jump_filter = false;  // libfreenect2 stage 1, approximated on depth
  double jump_filter_mm = 450.0;
  bool invalidate_grazing = true;
  double max_incidence_deg = 80.0;
  bool invalidate_low_amplitude = true;
  double min_amplitude = 0.01;  // of rho cos(theta) / (r / 1 m)^2
  double ir_albedo_min = 0.5;
  bool range_clip = true;
  double min_depth_mm = 500.0, max_depth_mm = 4500.0;

  // Colour.
  bool render_color = true;  // false: colour is a black image (faster depth-only runs)
  bool color_noise = true;   // needs noise
  double color_noise_dn = 2.0;
  cv::Vec3b color_miss_bgr{0, 0, 0};
};

// The real unit whose calibration is the default: the shipped camera file
// kinect2-196605135147.toml (config/cameras/ in the source tree,
// share/lenslet/cameras/ when installed; see pipeline/core/shipped_files.h).
std::filesystem::path defaultKinect2CameraFile();
// Default spec with the camera read from `path` (errors name the file, line and key).
Result<Kinect2SimSpec> kinect2SimSpecFromCameraFile(const std::filesystem::path& path);
Result<Kinect2SimSpec> defaultKinect2SimSpec();

// sigma_z in mm for depth z_mm and incidence angle theta (rad), as in step 3.
double axialNoiseSigmaMm(const Kinect2SimSpec& spec, double z_mm, double theta_rad);

class SimulatedKinect2 {
 public:
  // threads: render threads (0 = one per online core); also the Embree
  // device's. Throws std::invalid_argument for a camera without sizes or
  // focal lengths.
  SimulatedKinect2(const SceneDescription& scene, Kinect2SimSpec spec, int threads = 0);
  ~SimulatedKinect2();
  SimulatedKinect2(const SimulatedKinect2&) = delete;
  SimulatedKinect2& operator=(const SimulatedKinect2&) = delete;

  // The frame at time t (moving objects are re-posed), with timestamp_ns =
  // t * 1e9. One capture at a time.
  RgbdFrame capture(double t_seconds, uint64_t sequence);

  const Kinect2SimSpec& spec() const { return spec_; }
  // The world as of the last capture (or t = 0).
  const WorldTracer& world() const { return *world_; }

 private:
  void renderDepth(uint64_t sequence, cv::Mat& depth);
  void renderColor(uint64_t sequence, cv::Mat& color);

  Kinect2SimSpec spec_;
  ThreadPool pool_;
  std::unique_ptr<WorldTracer> world_;
  std::vector<Vec3> depth_ray_;    // unit ray per depth pixel
  std::vector<float> color_dirs_;  // unit ray per colour pixel in the depth frame, 3 floats
  Vec3 color_origin_mm_;           // colour camera centre in the depth frame
  // Per-depth-pixel buffers, kept across frames.
  std::vector<double> true_z_, cos_theta_, range_mm_, albedo_, mixed_z_;
};

}  // namespace lenslet::sim

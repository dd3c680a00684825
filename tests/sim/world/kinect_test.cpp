// The simulated Kinect v2's depth: exact geometry without noise, the noise
// model's statistics with it, flying pixels, invalid pixels, the range clip,
// and bit-exact determinism.

#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet::sim {
namespace {

constexpr double kPi = std::numbers::pi;

Kinect2SimSpec realUnit(bool noise) {
  Result<Kinect2SimSpec> spec = defaultKinect2SimSpec();
  if (!spec) {
    throw std::runtime_error(spec.error().message);
  }
  spec->noise = noise;
  spec->render_color = false;  // depth-only tests
  return *spec;
}

SceneDescription sceneFrom(std::string_view toml) {
  Result<SceneDescription> scene = parseScene(toml, "test.toml", {});
  if (!scene) {
    throw std::runtime_error(scene.error().message);
  }
  return *scene;
}

// Fankhauser et al.'s axial noise, written out independently of the simulator.
double expectedSigma(double z_mm, double theta) {
  const double z = z_mm / 1000.0;
  const double t = std::min(theta, 80.0 * kPi / 180.0);
  return 1.5 - 0.5 * z + 0.3 * z * z + 0.1 * std::pow(z, 1.5) * t * t / std::pow(kPi / 2 - t, 2);
}

// Per depth pixel: the undistorted ray (x, y, 1) of the real unit's depth camera.
std::vector<Vec3> depthRays(const Intrinsics& depth) {
  std::vector<Vec3> rays;
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      rays.push_back(depth.unprojectRay({double(u), double(v)}));
    }
  }
  return rays;
}

// Exact depth Z and incidence angle of each pixel's ray on an analytic surface
// (Z = 0 where it misses).
struct Truth {
  std::vector<double> z, theta;
};

Truth planeTruth(const std::vector<Vec3>& rays, const Vec3& p0, const Vec3& n) {
  Truth out;
  for (const Vec3& r : rays) {
    const double t = dot(p0, n) / dot(r, n);  // r.z = 1, so t = Z
    out.z.push_back(t > 0 ? t : 0);
    out.theta.push_back(std::acos(std::abs(dot(n, normalized(r)))));
  }
  return out;
}

Truth sphereTruth(const std::vector<Vec3>& rays, const Vec3& c, double radius) {
  Truth out;
  for (const Vec3& r : rays) {
    // |t r - c|^2 = R^2, smaller root; t = Z because r.z = 1.
    const double a = dot(r, r), b = dot(r, c), k = dot(c, c) - radius * radius;
    const double disc = b * b - a * k;
    if (disc <= 0) {
      out.z.push_back(0);
      out.theta.push_back(kPi / 2);
      continue;
    }
    const double t = (b - std::sqrt(disc)) / a;
    const Vec3 p = r * t;
    out.z.push_back(t);
    out.theta.push_back(std::acos(std::clamp(-dot((p - c) / radius, normalized(r)), 0.0, 1.0)));
  }
  return out;
}

// True where the pixel and its 8 neighbours see the analytic surface at an
// incidence below max_theta: away from silhouettes and grazing rims.
std::vector<bool> interior(const Truth& truth, int w, int h, double max_theta) {
  std::vector<bool> in(truth.z.size(), false);
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      bool ok = true;
      for (int dv = -1; dv <= 1 && ok; ++dv) {
        for (int du = -1; du <= 1 && ok; ++du) {
          const size_t j = static_cast<size_t>(v + dv) * w + static_cast<size_t>(u + du);
          ok = truth.z[j] > 0 && truth.theta[j] < max_theta;
        }
      }
      in[static_cast<size_t>(v) * w + static_cast<size_t>(u)] = ok;
    }
  }
  return in;
}

struct ErrorStats {
  size_t considered = 0, valid = 0, within_4_sigma = 0;
  double max_abs_error = 0, mean_error = 0, normalised_rms = 0;
  bool all_integer = true;
};

ErrorStats compare(const cv::Mat& depth, const Truth& truth, const std::vector<bool>& mask) {
  ErrorStats s;
  double sum = 0, sum_norm2 = 0;
  for (size_t i = 0; i < truth.z.size(); ++i) {
    if (!mask[i]) {
      continue;
    }
    ++s.considered;
    const float z =
        depth.at<float>(static_cast<int>(i / depth.cols), static_cast<int>(i % depth.cols));
    if (z == 0) {
      continue;
    }
    ++s.valid;
    const double e = z - truth.z[i];
    const double sigma = expectedSigma(truth.z[i], truth.theta[i]);
    s.max_abs_error = std::max(s.max_abs_error, std::abs(e));
    sum += e;
    sum_norm2 += (e / sigma) * (e / sigma);
    // 4 sigma of the Gaussian plus half a millimetre of quantisation.
    s.within_4_sigma += std::abs(e) < 4 * sigma + 0.5 ? 1 : 0;
    s.all_integer = s.all_integer && z == std::round(z);
  }
  if (s.valid > 0) {
    s.mean_error = sum / static_cast<double>(s.valid);
    s.normalised_rms = std::sqrt(sum_norm2 / static_cast<double>(s.valid));
  }
  return s;
}

TEST(SimWorldKinect, TiltedPlaneDepthIsExactWithoutNoiseAndFollowsTheNoiseModelWithIt) {
  const SceneDescription scene = sceneFrom(R"(
[[object]]
name = "wall"
type = "plane"
width_mm = 7000
height_mm = 7000
pose = { position_mm = [100, -50, 1500], rotation_deg = [10, 30, 0] }
texture = { type = "solid", color = [220, 220, 220] }
)");
  const Kinect2SimSpec exact_spec = realUnit(false);
  const Intrinsics& cam = exact_spec.camera.depth;
  const Mat3 r = rotationFromEulerDeg({10, 30, 0});
  const Vec3 normal = r * Vec3{0, 0, -1};
  const Truth truth = planeTruth(depthRays(cam), {100, -50, 1500}, normal);
  const std::vector<bool> all(truth.z.size(), true);

  SimulatedKinect2 exact(scene, exact_spec, 2);
  const ErrorStats e = compare(exact.capture(0.0, 1).depth_mm, truth, all);
  EXPECT_GT(e.valid, e.considered * 95 / 100);
  EXPECT_LT(e.max_abs_error, 0.01);

  SimulatedKinect2 noisy(scene, realUnit(true), 2);
  const ErrorStats n = compare(noisy.capture(0.0, 1).depth_mm, truth, all);
  EXPECT_GT(n.valid, n.considered * 95 / 100);
  EXPECT_GT(static_cast<double>(n.within_4_sigma), 0.995 * static_cast<double>(n.valid));
  EXPECT_LT(std::abs(n.mean_error), 0.05);
  // The noise is there, at the model's scale (quantisation adds ~2 %).
  EXPECT_GT(n.normalised_rms, 0.9);
  EXPECT_LT(n.normalised_rms, 1.15);
  EXPECT_TRUE(n.all_integer);  // 1 mm steps
}

TEST(SimWorldKinect, SphereDepthIsExactWithoutNoiseAndFollowsTheNoiseModelWithIt) {
  const Vec3 centre{30, -20, 1100};
  const double radius = 200;
  const SceneDescription scene = sceneFrom(R"(
[background]
distance_mm = 2000
[[object]]
name = "ball"
type = "sphere"
radius_mm = 200
pose = { position_mm = [30, -20, 1100], rotation_deg = [20, 40, 0] }
texture = { type = "checker", squares = 16, colors = ["#ffffff", "#808080"], resolution = 256 }
)");
  const Kinect2SimSpec exact_spec = realUnit(false);
  const Intrinsics& cam = exact_spec.camera.depth;
  const Truth truth = sphereTruth(depthRays(cam), centre, radius);
  const std::vector<bool> mask = interior(truth, cam.width, cam.height, 70.0 * kPi / 180.0);

  SimulatedKinect2 exact(scene, exact_spec, 2);
  const ErrorStats e = compare(exact.capture(0.0, 3).depth_mm, truth, mask);
  EXPECT_GT(e.considered, 10000u);
  EXPECT_EQ(e.valid, e.considered);
  EXPECT_LT(e.max_abs_error, 0.01);

  SimulatedKinect2 noisy(scene, realUnit(true), 2);
  const ErrorStats n = compare(noisy.capture(0.0, 3).depth_mm, truth, mask);
  EXPECT_GT(n.valid, n.considered * 99 / 100);
  EXPECT_GT(static_cast<double>(n.within_4_sigma), 0.995 * static_cast<double>(n.valid));
  EXPECT_LT(std::abs(n.mean_error), 0.1);
  EXPECT_GT(n.normalised_rms, 0.9);
  EXPECT_LT(n.normalised_rms, 1.15);
}

TEST(SimWorldKinect, SilhouettesHaveFlyingPixelsAndGrazingRimsHaveNoDepth) {
  const Vec3 centre{0, 0, 1000};
  const double radius = 150;
  const SceneDescription scene = sceneFrom(R"(
[background]
distance_mm = 1400
texture = { type = "solid", color = [200, 200, 200] }
[[object]]
name = "ball"
type = "sphere"
radius_mm = 150
pose = { position_mm = [0, 0, 1000] }
texture = { type = "solid", color = [230, 230, 230] }
)");
  Kinect2SimSpec raw = realUnit(false);  // every return, exact, no invalidation
  raw.invalidate_grazing = raw.invalidate_low_amplitude = raw.edge_filter = false;
  SimulatedKinect2 exact(scene, raw, 2);
  const cv::Mat truth_depth = exact.capture(0.0, 5).depth_mm;
  SimulatedKinect2 noisy(scene, realUnit(true), 2);
  const cv::Mat depth = noisy.capture(0.0, 5).depth_mm;
  const Intrinsics& cam = raw.camera.depth;
  const Truth sphere = sphereTruth(depthRays(cam), centre, radius);

  int flying = 0, rim = 0, rim_valid = 0, face = 0, face_valid = 0;
  for (int v = 1; v + 1 < cam.height; ++v) {
    for (int u = 1; u + 1 < cam.width; ++u) {
      const size_t i = static_cast<size_t>(v) * cam.width + static_cast<size_t>(u);
      const float z = depth.at<float>(v, u);
      // Exact foreground and background depth around the pixel.
      double fg = 1e9, bg = 0;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const double t = truth_depth.at<float>(v + dv, u + du);
          fg = std::min(fg, t);
          bg = std::max(bg, t);
        }
      }
      const double own = truth_depth.at<float>(v, u);
      if (z > 0 && bg - fg > 200 && z > fg + 10 && z < bg - 10 && std::abs(z - own) > 30) {
        ++flying;
      }
      if (sphere.z[i] > 0 && sphere.theta[i] > 82.0 * kPi / 180.0) {
        ++rim;
        rim_valid += z > 0 ? 1 : 0;
      }
      if (sphere.z[i] > 0 && sphere.theta[i] < 60.0 * kPi / 180.0) {
        ++face;
        face_valid += z > 0 ? 1 : 0;
      }
    }
  }
  EXPECT_GE(flying, 10) << "no mixed foreground/background depths at the silhouette";
  EXPECT_GT(rim, 50);
  EXPECT_EQ(rim_valid, 0) << "grazing pixels kept a depth";
  EXPECT_GT(face_valid, face * 99 / 100);
  // Without noise there are no flying pixels: each depth is foreground or background.
  Kinect2SimSpec clean = realUnit(false);
  SimulatedKinect2 quiet(scene, clean, 2);
  const cv::Mat clean_depth = quiet.capture(0.0, 5).depth_mm;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const float z = clean_depth.at<float>(v, u);
      if (z > 0) {
        EXPECT_FLOAT_EQ(z, truth_depth.at<float>(v, u)) << u << "," << v;
      }
    }
  }
}

TEST(SimWorldKinect, NoDepthOutsideTheWorkingRange) {
  const SceneDescription scene = sceneFrom(R"(
[[object]]
name = "far wall"
type = "plane"
width_mm = 14000
height_mm = 12000
pose = { position_mm = [0, 0, 4497] }
texture = { type = "solid", color = "#ffffff" }
[[object]]
name = "too close"
type = "box"
size_mm = [80, 80, 80]
pose = { position_mm = [0, 0, 420] }
)");
  SimulatedKinect2 noisy(scene, realUnit(true), 2);
  const cv::Mat depth = noisy.capture(0.0, 9).depth_mm;
  double max_depth = 0, min_depth = 1e9;
  int wall_valid = 0, wall_invalid = 0;
  const Intrinsics& cam = noisy.spec().camera.depth;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u);
      if (z > 0) {
        max_depth = std::max(max_depth, double(z));
        min_depth = std::min(min_depth, double(z));
      }
      const Vec3 r = cam.unprojectRay({double(u), double(v)});
      const bool on_box = std::abs(r.x * 380) < 35 && std::abs(r.y * 380) < 35;
      if (on_box) {
        EXPECT_EQ(z, 0.0f) << "depth " << z << " at " << u << "," << v << " in front of 0.5 m";
      } else if (std::abs(r.x * 380) > 60 || std::abs(r.y * 380) > 60) {
        (z > 0 ? wall_valid : wall_invalid) += 1;
      }
    }
  }
  EXPECT_LE(max_depth, 4500.0);
  EXPECT_GE(min_depth, 500.0);
  // The wall sits 3 mm inside the range: noise puts some of it beyond.
  EXPECT_GT(wall_valid, 10000);
  EXPECT_GT(wall_invalid, 10000);
}

TEST(SimWorldKinect, FramesAreDeterministicForSeedSequenceAndThreadCount) {
  Result<SceneDescription> scene = builtinScene("multi");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  Kinect2SimSpec spec = realUnit(true);
  spec.render_color = true;
  SimulatedKinect2 two(*scene, spec, 2);
  const RgbdFrame a = two.capture(0.5, 42);
  const RgbdFrame b = two.capture(0.5, 42);
  SimulatedKinect2 one(*scene, spec, 1);
  const RgbdFrame c = one.capture(0.5, 42);
  auto same = [](const cv::Mat& x, const cv::Mat& y) {
    return x.size() == y.size() && x.type() == y.type() && x.isContinuous() && y.isContinuous() &&
           std::memcmp(x.data, y.data, x.total() * x.elemSize()) == 0;
  };
  EXPECT_TRUE(same(a.depth_mm, b.depth_mm));
  EXPECT_TRUE(same(a.color, b.color));
  EXPECT_TRUE(same(a.depth_mm, c.depth_mm)) << "1 and 2 threads differ";
  EXPECT_TRUE(same(a.color, c.color)) << "1 and 2 threads differ";
  EXPECT_EQ(a.sequence, 42u);
  EXPECT_EQ(a.timestamp_ns, 500000000);
  EXPECT_EQ(a.depth_mm.size(), cv::Size(512, 424));
  EXPECT_EQ(a.color.size(), cv::Size(1920, 1080));

  // Another seed, or another frame of the sequence: other noise.
  spec.seed = 2;
  spec.render_color = false;
  SimulatedKinect2 other(*scene, spec, 2);
  const RgbdFrame d = other.capture(0.5, 42);
  const RgbdFrame e = other.capture(0.5, 43);
  int differ_seed = 0, differ_sequence = 0, valid = 0;
  for (int v = 0; v < a.depth_mm.rows; ++v) {
    for (int u = 0; u < a.depth_mm.cols; ++u) {
      const float z = a.depth_mm.at<float>(v, u);
      if (z > 0) {
        ++valid;
        differ_seed += z != d.depth_mm.at<float>(v, u) ? 1 : 0;
        differ_sequence += d.depth_mm.at<float>(v, u) != e.depth_mm.at<float>(v, u) ? 1 : 0;
      }
    }
  }
  EXPECT_GT(valid, 50000);
  EXPECT_GT(differ_seed, valid / 2);
  EXPECT_GT(differ_sequence, valid / 2);
}

TEST(SimWorldKinect, CameraFilesAreTheRealUnitsAndErrorsNameTheFile) {
  EXPECT_EQ(defaultKinect2CameraFile().filename(), "kinect2-196605135147.toml");
  const Kinect2SimSpec spec = realUnit(true);
  EXPECT_EQ(spec.camera.depth.width, 512);
  EXPECT_EQ(spec.camera.color.width, 1920);
  EXPECT_TRUE(spec.camera.depth.hasDistortion());
  Result<Kinect2SimSpec> missing = kinect2SimSpecFromCameraFile("/nonexistent/cam.toml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("/nonexistent/cam.toml"), std::string::npos);
  // A spec without a camera is a programming error.
  Result<SceneDescription> scene = builtinScene("basic");
  ASSERT_TRUE(scene.ok());
  EXPECT_THROW(SimulatedKinect2(*scene, Kinect2SimSpec{}, 1), std::invalid_argument);
}

TEST(SimWorldKinect, NoiseSigmaMatchesTheSpecsWorkedValues) {
  const Kinect2SimSpec spec;
  // docs/spec/kinect2-noise.md, "Axial noise": 1.3 / 1.7 / 2.7 / 4.3 mm at 1 / 2 / 3 / 4 m, theta =
  // 0; at 1 m the angle term adds 0.4 mm at 60 deg and 2.5 mm at 75 deg.
  EXPECT_NEAR(axialNoiseSigmaMm(spec, 1000, 0), 1.3, 0.05);
  EXPECT_NEAR(axialNoiseSigmaMm(spec, 2000, 0), 1.7, 0.05);
  EXPECT_NEAR(axialNoiseSigmaMm(spec, 3000, 0), 2.7, 0.05);
  EXPECT_NEAR(axialNoiseSigmaMm(spec, 4000, 0), 4.3, 0.05);
  EXPECT_NEAR(axialNoiseSigmaMm(spec, 1000, 60 * kPi / 180) - 1.3, 0.4, 0.05);
  EXPECT_NEAR(axialNoiseSigmaMm(spec, 1000, 75 * kPi / 180) - 1.3, 2.5, 0.05);
  // The angle term is clamped at 80 deg.
  EXPECT_DOUBLE_EQ(axialNoiseSigmaMm(spec, 1000, 89 * kPi / 180),
                   axialNoiseSigmaMm(spec, 1000, 80 * kPi / 180));
}

}  // namespace
}  // namespace lenslet::sim

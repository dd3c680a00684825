#include "sim/world/simulated_kinect2.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "pipeline/camera/camera_file.h"
#include "pipeline/core/shipped_files.h"
#include "sim/world/counter_random.h"

namespace lenslet::sim {

namespace {

// Random streams (counter_random.h): one id per kind of draw.
constexpr uint64_t kStreamFlying = 0x1001;
constexpr uint64_t kStreamAxial = 0x1002;
constexpr uint64_t kStreamColor = 0x2000;

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Standard normal quantiles at (k + 1/2) / 65536: one 64-bit counter hash then
// gives the three colour channels' noise by table lookup (tails to 4.3 sigma,
// plenty for sensor noise of a few DN), which keeps the 2 Mpixel colour image
// cheap. Built once, by bisection on the normal CDF.
const std::array<float, 65536>& normalQuantiles() {
  static const std::array<float, 65536> table = [] {
    std::array<float, 65536> q{};
    for (size_t k = 0; k < q.size(); ++k) {
      const double p = (static_cast<double>(k) + 0.5) / static_cast<double>(q.size());
      double lo = -10, hi = 10;
      for (int it = 0; it < 48; ++it) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::numbers::sqrt2) < p ? lo : hi) = mid;
      }
      q[k] = static_cast<float>(0.5 * (lo + hi));
    }
    return q;
  }();
  return table;
}

void checkCamera(const Intrinsics& in, const char* which) {
  if (in.width <= 0 || in.height <= 0 || !(in.fx > 0) || !(in.fy > 0)) {
    throw std::invalid_argument(std::string("SimulatedKinect2: the ") + which +
                                " camera has no size or focal length");
  }
}

}  // namespace

std::filesystem::path defaultKinect2CameraFile() {
  constexpr const char* kName = "kinect2-196605135147.toml";
  if (auto found = findShipped(ShippedKind::Cameras, kName)) {
    return *found;
  }
  // Not shipped here: a name that the loader's error will show as missing.
  const auto dirs = shippedDirs(ShippedKind::Cameras);
  return (dirs.empty() ? std::filesystem::path("cameras") : dirs.front()) / kName;
}

Result<Kinect2SimSpec> kinect2SimSpecFromCameraFile(const std::filesystem::path& path) {
  Result<CameraModel> camera = loadCameraFile(path);
  if (!camera) {
    return camera.error();
  }
  Kinect2SimSpec spec;
  spec.camera = *camera;
  return spec;
}

Result<Kinect2SimSpec> defaultKinect2SimSpec() {
  return kinect2SimSpecFromCameraFile(defaultKinect2CameraFile());
}

double axialNoiseSigmaMm(const Kinect2SimSpec& spec, double z_mm, double theta_rad) {
  const double z = z_mm / 1000.0;
  const double theta = std::clamp(theta_rad, 0.0, spec.angle_term_max_deg * kDegToRad);
  const double ratio = theta / (std::numbers::pi / 2 - theta);
  const double sigma = spec.axial_a0 + spec.axial_a1 * z + spec.axial_a2 * z * z +
                       spec.axial_a3 * std::pow(z, 1.5) * ratio * ratio;
  return std::max(0.0, sigma);
}

SimulatedKinect2::SimulatedKinect2(const SceneDescription& scene, Kinect2SimSpec spec, int threads)
    : spec_(std::move(spec)), pool_(threads) {
  checkCamera(spec_.camera.depth, "depth");
  checkCamera(spec_.camera.color, "colour");
  world_ = std::make_unique<WorldTracer>(scene, 0.0, pool_.threadCount());

  const Intrinsics& depth = spec_.camera.depth;
  const size_t depth_pixels = static_cast<size_t>(depth.width) * depth.height;
  std::vector<Vec3> dirs(depth_pixels);
  pool_.parallelFor(static_cast<size_t>(depth.height), [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      for (int u = 0; u < depth.width; ++u) {
        dirs[v * static_cast<size_t>(depth.width) + static_cast<size_t>(u)] =
            normalized(depth.unprojectRay({static_cast<double>(u), static_cast<double>(v)}));
      }
    }
  });
  depth_ray_.swap(dirs);

  // Colour rays: Xc = R Xd + t, so the colour camera's centre is -R^T t and a
  // colour-frame direction r maps to R^T r in the depth frame.
  const Intrinsics& color = spec_.camera.color;
  const Mat3 rt = spec_.camera.rotation.transposed();
  color_origin_mm_ = -(rt * spec_.camera.translation_mm);
  color_dirs_.resize(spec_.render_color ? 3 * static_cast<size_t>(color.width) * color.height : 0);
  pool_.parallelFor(color_dirs_.empty() ? 0 : static_cast<size_t>(color.height), [&](size_t begin,
                                                                                     size_t end) {
    for (size_t v = begin; v < end; ++v) {
      for (int u = 0; u < color.width; ++u) {
        const Vec3 r =
            normalized(rt * color.unprojectRay({static_cast<double>(u), static_cast<double>(v)}));
        float* out =
            &color_dirs_[3 * (v * static_cast<size_t>(color.width) + static_cast<size_t>(u))];
        out[0] = static_cast<float>(r.x);
        out[1] = static_cast<float>(r.y);
        out[2] = static_cast<float>(r.z);
      }
    }
  });
  true_z_.assign(depth_pixels, 0.0);
  cos_theta_.assign(depth_pixels, 0.0);
  range_mm_.assign(depth_pixels, 0.0);
  albedo_.assign(depth_pixels, 0.0);
  mixed_z_.assign(depth_pixels, 0.0);
}

SimulatedKinect2::~SimulatedKinect2() = default;

RgbdFrame SimulatedKinect2::capture(double t_seconds, uint64_t sequence) {
  world_->setTime(t_seconds);
  RgbdFrame frame;
  frame.camera = spec_.camera;
  frame.sequence = sequence;
  frame.timestamp_ns = static_cast<int64_t>(std::llround(t_seconds * 1e9));
  frame.depth_mm = cv::Mat(spec_.camera.depth.height, spec_.camera.depth.width, CV_32FC1);
  frame.color = cv::Mat(spec_.camera.color.height, spec_.camera.color.width, CV_8UC3);
  renderDepth(sequence, frame.depth_mm);
  renderColor(sequence, frame.color);
  return frame;
}

void SimulatedKinect2::renderDepth(uint64_t sequence, cv::Mat& depth) {
  const int w = spec_.camera.depth.width, h = spec_.camera.depth.height;
  const auto W = static_cast<size_t>(w);
  const Kinect2SimSpec& s = spec_;
  const bool noise = s.noise;

  // 1. Ground truth per pixel.
  pool_.parallelFor(static_cast<size_t>(h), [&](size_t begin, size_t end) {
    std::vector<WorldRay> rays(W);
    std::vector<std::optional<SurfaceSample>> hits(W);
    for (size_t v = begin; v < end; ++v) {
      for (size_t u = 0; u < W; ++u) {
        rays[u] = WorldRay{Vec3{}, depth_ray_[v * W + u]};
      }
      world_->traceMany(rays, hits);
      for (size_t u = 0; u < W; ++u) {
        const size_t i = v * W + u;
        if (!hits[u]) {
          true_z_[i] = 0;
          continue;
        }
        const SurfaceSample& hit = *hits[u];
        true_z_[i] = hit.point_mm.z > 0 ? hit.point_mm.z : 0.0;
        cos_theta_[i] = std::clamp(-dot(hit.normal, rays[u].dir), 0.0, 1.0);
        range_mm_[i] = hit.t;
        const double luma =
            (0.114 * hit.color[0] + 0.587 * hit.color[1] + 0.299 * hit.color[2]) / 255.0;
        albedo_[i] = s.ir_albedo_min + (1.0 - s.ir_albedo_min) * luma;
      }
    }
  });

  // 3x3 neighbourhood extremes of a per-pixel array over pixels with a return.
  auto extremes = [&](const std::vector<double>& z, int u, int v, bool with_centre, double& lo,
                      double& hi) {
    lo = 1e300;
    hi = -1e300;
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        if (!with_centre && du == 0 && dv == 0) {
          continue;
        }
        const int x = u + du, y = v + dv;
        if (x < 0 || y < 0 || x >= w || y >= h) {
          continue;
        }
        const double value = z[static_cast<size_t>(y) * W + static_cast<size_t>(x)];
        if (value > 0) {
          lo = std::min(lo, value);
          hi = std::max(hi, value);
        }
      }
    }
    return lo <= hi;
  };

  // 2-3. Flying pixels, axial noise, offset.
  pool_.parallelFor(static_cast<size_t>(h), [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      for (size_t u = 0; u < W; ++u) {
        const size_t i = v * W + u;
        double z = true_z_[i];
        if (z <= 0) {
          mixed_z_[i] = 0;
          continue;
        }
        if (noise && s.flying_pixels) {
          double lo = 0, hi = 0;
          if (extremes(true_z_, static_cast<int>(u), static_cast<int>(v), true, lo, hi) &&
              hi - lo > s.flying_jump_mm) {
            const double wt = counterUniform(s.seed, sequence, i, kStreamFlying);
            z = wt * lo + (1.0 - wt) * hi;
          }
        }
        if (noise && s.axial_noise) {
          const double theta = std::acos(cos_theta_[i]);
          z += axialNoiseSigmaMm(s, z, theta) * counterGaussian(s.seed, sequence, i, kStreamAxial);
        }
        if (noise) {
          z += s.depth_offset_mm;
        }
        mixed_z_[i] = z > 0 ? z : 1e-9;  // keep "has a return" for the filters below
      }
    }
  });

  // 4-5. Invalidation, quantisation, range clip.
  const double cos_grazing = std::cos(s.max_incidence_deg * kDegToRad);
  pool_.parallelFor(static_cast<size_t>(h), [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      float* out = depth.ptr<float>(static_cast<int>(v));
      for (size_t u = 0; u < W; ++u) {
        const size_t i = v * W + u;
        double z = mixed_z_[i];
        out[u] = 0.0f;
        if (z <= 0 || true_z_[i] <= 0) {
          continue;
        }
        double lo = 0, hi = 0;
        const bool neighbours =
            extremes(mixed_z_, static_cast<int>(u), static_cast<int>(v), false, lo, hi);
        if (s.edge_filter && neighbours && z - lo > s.edge_below_mm && hi - z > s.edge_above_mm &&
            hi - lo > s.edge_span_mm) {
          continue;
        }
        if (s.jump_filter && neighbours && std::max(hi - z, z - lo) >= s.jump_filter_mm) {
          continue;
        }
        if (s.invalidate_grazing && cos_theta_[i] < cos_grazing) {
          continue;
        }
        if (s.invalidate_low_amplitude) {
          const double r_m = range_mm_[i] / 1000.0;
          if (albedo_[i] * cos_theta_[i] / (r_m * r_m) < s.min_amplitude) {
            continue;
          }
        }
        if (noise && s.quantize_1mm) {
          z = std::round(z);
        }
        if (s.range_clip && (z < s.min_depth_mm || z > s.max_depth_mm)) {
          continue;
        }
        out[u] = static_cast<float>(z);
      }
    }
  });
}

void SimulatedKinect2::renderColor(uint64_t sequence, cv::Mat& color) {
  if (!spec_.render_color) {
    color.setTo(cv::Scalar(0, 0, 0));
    return;
  }
  const Kinect2SimSpec& s = spec_;
  const bool add_noise = s.noise && s.color_noise && s.color_noise_dn > 0;
  const auto W = static_cast<size_t>(color.cols);
  const std::array<float, 65536>& quantiles = normalQuantiles();
  pool_.parallelFor(static_cast<size_t>(color.rows), [&](size_t begin, size_t end) {
    std::vector<WorldRay> rays(W);
    std::vector<std::optional<SurfaceSample>> hits(W);
    for (size_t v = begin; v < end; ++v) {
      for (size_t u = 0; u < W; ++u) {
        const float* d = &color_dirs_[3 * (v * W + u)];
        rays[u] = WorldRay{color_origin_mm_, Vec3{d[0], d[1], d[2]}};
      }
      world_->traceMany(rays, hits);
      auto* out = color.ptr<cv::Vec3b>(static_cast<int>(v));
      for (size_t u = 0; u < W; ++u) {
        const cv::Vec3b c = hits[u] ? hits[u]->color : s.color_miss_bgr;
        if (!add_noise) {
          out[u] = c;
          continue;
        }
        const uint64_t bits = counterHash(s.seed, sequence, v * W + u, kStreamColor);
        for (int k = 0; k < 3; ++k) {
          const double value = c[k] + s.color_noise_dn * quantiles[(bits >> (16 * k)) & 0xFFFF];
          out[u][k] = static_cast<uint8_t>(std::clamp(value, 0.0, 255.0) + 0.5);
        }
      }
    }
  });
}

}  // namespace lenslet::sim

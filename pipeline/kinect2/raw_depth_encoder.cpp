#include "pipeline/kinect2/raw_depth_encoder.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/kinect2/depth_decoder.h"
#include "pipeline/kinect2/depth_model.h"
#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {
namespace {

constexpr int kW = kDepthWidth;
constexpr int kH = kDepthHeight;
constexpr std::size_t kPixels = std::size_t{kW} * kH;
constexpr double kTwoPi = 6.283185307179586;

// Nearest 11-bit code of a signed measurement (the companding of 4.5 run
// backwards). Never code 1024 (saturated): -0 is written as 0.
uint16_t codeOfMeasurement(double value) {
  const double magnitude = std::abs(value);
  long m;
  if (magnitude < 256.0) {
    m = std::lround(magnitude);
  } else {
    const int segment = std::min(5, int(std::floor(std::log2(magnitude / 256.0))));
    const double base = double(256 << segment), step = double(2 << segment);
    m = 256 + 128 * segment + std::lround((magnitude - base) / step);
  }
  m = std::clamp(m, 0L, 1023L);
  return uint16_t(value < 0 && m > 0 ? (0x400 | m) : m);
}

// ORs an 11-bit code into a zeroed stream row at storage slot `slot`.
void packSlot(uint8_t* row, int slot, uint16_t code) {
  const std::size_t bit = 11 * std::size_t(slot);
  const uint32_t bits = uint32_t(code) << (bit % 8);
  for (std::size_t i = 0; i < 3 && bit / 8 + i < kDepthRowBytes; ++i) {
    row[bit / 8 + i] |= uint8_t(bits >> (8 * i));
  }
}

// The inverse of model::depthOfPhase: z = Z*phi^2 / (phi - c), c = 90*Z*X /
// (4 * 2083.333^2 * 8192); the root near z/Z.
double phaseOfDepth(double z, double xtable, double ztable) {
  const double u = model::kUnambiguousDistMm;
  const double c = model::kEmitterTerm * ztable * xtable / (4.0 * u * u * 8192.0);
  const double disc = std::max(0.0, z * z - 4.0 * ztable * z * c);
  return (z + std::sqrt(disc)) / (2.0 * ztable);
}

double fractionalPart(double v) {
  return v - std::floor(v);
}

uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace

RawDepthEncoder::RawDepthEncoder(const DepthCameraParams& params, const P0Tables& p0) {
  for (const auto& table : p0.table) {
    if (table.size() != kPixels)
      throw std::invalid_argument("RawDepthEncoder: P0 table size");
  }
  model::XZTables xz = model::computeXZTables(params);
  xtable_ = std::move(xz.x);
  ztable_ = std::move(xz.z);
  for (std::size_t k = 0; k < 3; ++k) {
    theta_[k].resize(kPixels);
    for (std::size_t p = 0; p < kPixels; ++p) {
      theta_[k][p] = -kP0PhaseScaleLibfreenect2 * double(p0.table[k][p]);
    }
  }
}

std::vector<uint8_t> RawDepthEncoder::encode(const cv::Mat& depth_mm,
                                             const cv::Mat& amplitude) const {
  if (depth_mm.type() != CV_32FC1 || amplitude.type() != CV_32FC1 || depth_mm.rows != kH ||
      depth_mm.cols != kW || amplitude.size() != depth_mm.size()) {
    throw std::invalid_argument("encodeRawDepth: depth and amplitude must be 424x512 CV_32FC1");
  }
  // The decoder's unwrapped phase t10 is 0.333333 * (0.333333 + 0.066667 +
  // 0.5) * d for a distance of d units of 625 mm; invert its own constants.
  const double phase_per_unit = 0.333333f * (0.333333f + 0.066667f + 0.5f);
  const double periods[3] = {3.0, 15.0, 2.0};  // in 625 mm units, per group
  double step_cos[3], step_sin[3];
  for (int j = 0; j < 3; ++j) {
    step_cos[j] = std::cos(double(model::kPhaseStepRad[j]));
    step_sin[j] = std::sin(double(model::kPhaseStepRad[j]));
  }

  std::vector<uint8_t> raw(kRawDepthFrameBytes, 0);
  for (int y = 0; y < kH; ++y) {
    const std::size_t row_offset = std::size_t(streamRowOfOutputRow(y)) * kDepthRowBytes;
    const float* depth_row = depth_mm.ptr<float>(y);
    const float* amplitude_row = amplitude.ptr<float>(y);
    for (int x = 1; x < kW - 1; ++x) {  // device columns 0 and 511 are never decoded
      const std::size_t p = std::size_t(y) * kW + std::size_t(x);
      const float z = depth_row[kW - 1 - x];  // the device image is mirrored
      const float ir = amplitude_row[kW - 1 - x];
      const int slot = slotOfColumn(x);
      if (!(z > 0.0f) || !(ir > 0.0f) || !(ztable_[p] > 0.0f)) {
        continue;  // zero measurements: no amplitude, invalid
      }
      const double units = phaseOfDepth(z, xtable_[p], ztable_[p]) / phase_per_unit;
      for (std::size_t k = 0; k < 3; ++k) {
        // Decoded (a, b) = 1.5 * gain * M * (cos, sin)(alpha - theta), and
        // amplitude = ab_multiplier * |(a, b)|; the IR output is 16x the mean.
        const double psi = kTwoPi * fractionalPart(units / periods[k]);
        const double magnitude = double(ir) / model::kAbOutputMultiplier /
                                 (model::kAbMultiplier * 1.5 * model::kAbMultiplierPerFrq[k]);
        const double alpha = psi + theta_[k][p];
        const double c = magnitude * std::cos(alpha), s = magnitude * std::sin(alpha);
        for (std::size_t j = 0; j < 3; ++j) {
          const double m = c * step_cos[j] - s * step_sin[j];  // M cos(alpha + phi_j)
          packSlot(raw.data() + (3 * k + j) * kSubImageBytes + row_offset, slot,
                   codeOfMeasurement(m));
        }
      }
      packSlot(raw.data() + 9 * kSubImageBytes + row_offset, slot,
               codeOfMeasurement(std::min(double(ir) / model::kAbOutputMultiplier, 16320.0)));
    }
  }
  return raw;
}

std::vector<uint8_t> encodeRawDepth(const cv::Mat& depth_mm, const cv::Mat& amplitude,
                                    const DepthCameraParams& params, const P0Tables& p0) {
  return RawDepthEncoder(params, p0).encode(depth_mm, amplitude);
}

P0Tables syntheticP0Tables(uint64_t seed) {
  P0Tables tables;
  uint64_t state = seed;
  for (std::size_t k = 0; k < 3; ++k) {
    tables.table[k].resize(kPixels);
    // A smooth offset of a few thousand units across the sensor, different
    // per group, plus a little per-pixel scatter.
    const double base = 2000.0 + 4000.0 * double(k) + double(splitmix64(state) % 1000);
    const double gx = double(splitmix64(state) % 2000) - 1000.0;
    const double gy = double(splitmix64(state) % 2000) - 1000.0;
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        const double u = double(x) / kW - 0.5, v = double(y) / kH - 0.5;
        const double noise = double(splitmix64(state) % 41) - 20.0;
        const double value = base + gx * u + gy * v + 1500.0 * (u * u + v * v) + noise;
        tables.table[k][std::size_t(y) * kW + std::size_t(x)] =
            uint16_t(std::clamp(std::lround(value), 0L, 65535L));
      }
    }
  }
  return tables;
}

DepthCameraParams typicalDepthCameraParams() {
  DepthCameraParams p{};
  p.fx = 365.5f;
  p.fy = 365.5f;
  p.cx = 261.0f;
  p.cy = 204.0f;
  p.k1 = 0.09f;
  p.k2 = -0.27f;
  p.p1 = 0.0f;
  p.p2 = 0.0f;
  p.k3 = 0.10f;
  return p;
}

ColorCameraParams typicalColorCameraParams() {
  ColorCameraParams p{};
  p.color_f = 1081.37f;
  p.color_cx = 959.5f;
  p.color_cy = 539.5f;
  p.shift_d = 863.0f;
  p.shift_m = 52.0f;
  // Order: x^3, y^3, x^2y, xy^2, x^2, y^2, xy, x, y, 1. The linear terms give
  // about color_f / fx = 2.96 colour pixels per depth pixel (0.65 / q_c *
  // q_d); the rest is a small offset and a mild cubic term.
  p.mx = {1.0e-4f, 0.0f, 0.0f, 1.0e-4f, 0.0f, 0.0f, 0.0f, 0.651f, 0.0f, 0.02f};
  p.my = {0.0f, 1.0e-4f, 1.0e-4f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.651f, 0.005f};
  return p;
}

}  // namespace lenslet::kinect2

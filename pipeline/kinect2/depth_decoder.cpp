#include "pipeline/kinect2/depth_decoder.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "pipeline/kinect2/depth_model.h"

namespace lenslet::kinect2 {
namespace {

constexpr int kW = kDepthWidth;
constexpr int kH = kDepthHeight;
constexpr std::size_t kPixels = std::size_t{kW} * kH;
constexpr float kPi = 3.14159265358979f;
constexpr float kTwoPi = 2.0f * kPi;

// 5.2 parameters used only here.
constexpr float kBilateralAbThreshold2 =
    3.0f * 3.0f / (model::kAbMultiplier * model::kAbMultiplier);  // 20.25
constexpr float kBilateralMaxEdge = 2.5f;
constexpr float kBilateralExp = 5.0f;
constexpr float kGaussCorner = 0.1069973f, kGaussEdge = 0.1131098f, kGaussCentre = 0.1195716f;
constexpr float kAbConfidenceSlope = -0.5330578f;
constexpr float kAbConfidenceOffset = 0.7694894f;
constexpr float kMinDealiasConfidence = 0.3490659f;
constexpr float kMaxDealiasConfidence = 0.6108653f;
constexpr float kEdgeAbAvgMinValue = 50.0f;
constexpr float kEdgeAbStdDevThreshold = 0.05f;
constexpr float kEdgeCloseDelta = 50.0f;
constexpr float kEdgeFarDelta = 30.0f;
constexpr float kEdgeMaxDelta = 100.0f;
constexpr float kEdgeAvgDelta = 0.0f;

// The bilateral range kernel exp(-1.442695 * E * delta) for delta in [0, 1],
// tabulated with linear interpolation (relative error < 1e-5): 24 exp() a
// pixel would cost more than the rest of the decoder.
constexpr int kRangeKernelSteps = 1024;
struct RangeKernel {
  std::array<float, kRangeKernelSteps + 2> value;
  RangeKernel() {
    for (int i = 0; i <= kRangeKernelSteps + 1; ++i) {
      value[std::size_t(i)] =
          std::exp(-1.442695f * kBilateralExp * float(i) / float(kRangeKernelSteps));
    }
  }
  float operator()(float delta) const {
    const float position = std::clamp(delta, 0.0f, 1.0f) * float(kRangeKernelSteps);
    const int index = int(position);
    const float fraction = position - float(index);
    return value[std::size_t(index)] +
           fraction * (value[std::size_t(index) + 1] - value[std::size_t(index)]);
  }
};

// atan2 folded into [0, 2pi), with a minimax polynomial for atan on [0, 1]
// (Abramowitz & Stegun 4.4.49, |error| < 1e-5 rad, i.e. < 0.01 mm of depth
// per group): three std::atan2 a pixel are a third of the frame budget.
inline float phaseOf(float b, float a) {
  const float ax = std::abs(a), ay = std::abs(b);
  const float hi = std::max(ax, ay), lo = std::min(ax, ay);
  if (!(hi > 0.0f)) {
    return 0.0f;  // zero vector (and NaN) -> 0, as 5.5 says
  }
  const float t = lo / hi, t2 = t * t;
  float r = t * (0.9998660f +
                 t2 * (-0.3302995f + t2 * (0.1801410f + t2 * (-0.0851330f + t2 * 0.0208351f))));
  if (ay > ax)
    r = 0.5f * kPi - r;
  if (a < 0.0f)
    r = kPi - r;
  if (b < 0.0f)
    r = kTwoPi - r;
  return r;
}

inline uint32_t load32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, sizeof v);
  return v;  // little-endian host (static_assert in device_params.cpp)
}

const std::array<float, 2048>& measurementTable() {
  static const std::array<float, 2048> table = [] {
    std::array<float, 2048> t{};
    for (uint16_t c = 0; c < 2048; ++c)
      t[c] = float(measurementOfCode(c));
    return t;
  }();
  return table;
}

// 5.5: the three wrapped phases and amplitudes -> unwrapped phase in units
// of 2083.333 mm (0 = invalid); ir_sum receives the summed amplitude.
inline float unwrappedPhase(const float* ab, float& ir_sum) {
  float phase[3], amp[3];
  for (int k = 0; k < 3; ++k) {
    const float a = ab[2 * k], b = ab[2 * k + 1];
    phase[k] = phaseOf(b, a);
    amp[k] = model::kAbMultiplier * std::sqrt(a * a + b * b);
  }
  ir_sum = amp[0] + amp[1] + amp[2];
  const float amp_min = std::min({amp[0], amp[1], amp[2]});
  if (amp_min < model::kIndividualAbThreshold || ir_sum < model::kAbThreshold) {
    return 0.0f;
  }
  const float t0 = phase[0] * (3.0f / kTwoPi);
  const float t1 = phase[1] * (15.0f / kTwoPi);
  const float t2 = phase[2] * (2.0f / kTwoPi);
  const float t5 = 3.0f * std::floor((t1 - t0) * 0.333333f + 0.5f) + t0;
  const float d = std::abs(t5 - t2);
  const float rho = d - 2.0f * std::floor(d * 0.5f);  // |t5 - t2| mod 2
  float t6 = t5, t7 = t1;
  if (rho > 0.5f && rho < 1.5f) {  // odd: one more group-1 period
    t6 += 15.0f;
    t7 += 15.0f;
  }
  const float t8 = 0.5f * (2.0f * std::floor((t6 - t2) * 0.5f + 0.5f) + t2);
  t6 *= 0.333333f;
  t7 *= 0.066667f;
  const float t9 = t6 + t7 + t8;
  const float t10 = t9 < 0.0f ? 0.0f : 0.333333f * t9;

  // Consistency: the cross product of the three cycle counts with the unit
  // frequency vector vanishes when they agree.
  const float big6 = kTwoPi * t6, big7 = kTwoPi * t7, big8 = kTwoPi * t8;
  const float e8 = 0.826977f * big7 - 0.110264f * big8;
  const float e6 = 0.551318f * big8 - 0.826977f * big6;
  const float e7 = 0.110264f * big6 - 0.551318f * big7;
  const float norm2 = e6 * e6 + e7 * e7 + e8 * e8;
  constexpr float kMin2 = kMinDealiasConfidence * kMinDealiasConfidence;
  constexpr float kMax2 = kMaxDealiasConfidence * kMaxDealiasConfidence;
  if (norm2 <= kMin2)
    return t10;  // below the smallest possible confidence
  if (norm2 > kMax2)
    return 0.0f;
  const float amp_max = std::max({amp[0], amp[1], amp[2]});  // slope < 0: A_max
  float gamma = std::exp(
      3.321928f * (0.301030f * kAbConfidenceSlope * std::log(amp_max) + kAbConfidenceOffset));
  gamma = std::clamp(gamma, kMinDealiasConfidence, kMaxDealiasConfidence);
  return gamma * gamma >= norm2 ? t10 : 0.0f;
}

}  // namespace

int16_t measurementOfCode(uint16_t code) {
  code &= 0x7FF;
  if (code == 1024)
    return kSaturatedMeasurement;
  const int m = code & 0x3FF;
  int v;
  if (m < 256) {
    v = m;
  } else {
    const int segment = (m - 256) / 128;  // 0..5 for 256..1023
    v = (256 << segment) + ((m - 256 - 128 * segment) << (segment + 1));
  }
  return int16_t((code & 0x400) ? -v : v);
}

uint16_t unpackSlot(std::span<const uint8_t> row, int slot) {
  const std::size_t bit = 11 * std::size_t(slot);
  uint32_t bits = 0;
  for (std::size_t i = 0; i < 3 && bit / 8 + i < row.size(); ++i) {
    bits |= uint32_t(row[bit / 8 + i]) << (8 * i);
  }
  return uint16_t((bits >> (bit % 8)) & 0x7FF);
}

struct DepthDecoder::Scratch {
  std::vector<float> ab = std::vector<float>(6 * kPixels);  // a0 b0 a1 b1 a2 b2 per pixel
  std::vector<float> mag2 = std::vector<float>(3 * kPixels);
  std::vector<float> inv_norm = std::vector<float>(3 * kPixels);  // 0 for a zero vector
  std::vector<float> z = std::vector<float>(kPixels);
  std::vector<float> ir_sum = std::vector<float>(kPixels);
  std::vector<uint8_t> edge_pass = std::vector<uint8_t>(kPixels);
};

DepthDecoder::DepthDecoder(const DepthCameraParams& params, const P0Tables& p0,
                           DepthDecoderOptions options, double p0_phase_scale)
    : options_(options), scratch_(std::make_unique<Scratch>()) {
  for (const auto& table : p0.table) {
    if (table.size() != kPixels) {
      throw std::invalid_argument(
          fmt::format("DepthDecoder: a P0 table holds {} values, not {}", table.size(), kPixels));
    }
  }
  model::XZTables xz = model::computeXZTables(params);
  xtable_ = std::move(xz.x);
  ztable_ = std::move(xz.z);
  unconverged_ = xz.unconverged;
  if (unconverged_ > 0) {
    fmt::print(stderr, "Kinect v2 depth decoder: undistortion did not converge at {} pixels\n",
               unconverged_);
  }
  trig_.resize(6 * kPixels);
  for (std::size_t p = 0; p < kPixels; ++p) {
    for (std::size_t k = 0; k < 3; ++k) {
      const double theta = -p0_phase_scale * double(p0.table[k][p]);
      trig_[6 * p + 2 * k] = float(model::kAbMultiplierPerFrq[k] * std::cos(theta));
      trig_[6 * p + 2 * k + 1] = float(model::kAbMultiplierPerFrq[k] * std::sin(theta));
    }
  }
  for (int x = 0; x < kW; ++x)
    column_bit_[std::size_t(x)] = uint32_t(11 * slotOfColumn(x));
}

DepthDecoder::~DepthDecoder() = default;

DecodedDepth DepthDecoder::decode(std::span<const uint8_t> raw_frame) const {
  if (raw_frame.size() != kRawDepthFrameBytes) {
    throw std::invalid_argument(fmt::format("DepthDecoder::decode: raw frame of {} bytes, not {}",
                                            raw_frame.size(), kRawDepthFrameBytes));
  }
  DecodedDepth out{cv::Mat(kH, kW, CV_32FC1), cv::Mat(kH, kW, CV_32FC1)};
  std::unique_lock lock(scratch_mutex_, std::try_to_lock);
  if (lock.owns_lock()) {
    decodeInto(raw_frame, *scratch_, out);
  } else {
    Scratch own;
    decodeInto(raw_frame, own, out);
  }
  return out;
}

void DepthDecoder::decodeInto(std::span<const uint8_t> raw, Scratch& s, DecodedDepth& out) const {
  const std::array<float, 2048>& lut = measurementTable();
  const float cos1 = std::cos(model::kPhaseStepRad[1]), sin1 = std::sin(model::kPhaseStepRad[1]);
  const float cos2 = std::cos(model::kPhaseStepRad[2]), sin2 = std::sin(model::kPhaseStepRad[2]);
  const uint8_t* data = raw.data();

  // Stage 1 (5.3): nine measurements -> (a, b) per group, and the IR output.
  for (int y = 0; y < kH; ++y) {
    const uint32_t row_bit = uint32_t(streamRowOfOutputRow(y)) * uint32_t(kDepthRowBytes) * 8;
    float* ir_row = out.ir.ptr<float>(y);
    for (int x = 0; x < kW; ++x) {
      const std::size_t p = std::size_t(y) * kW + std::size_t(x);
      float* ab = &s.ab[6 * p];
      float ir = 0.0f;
      if (x == 0 || x == kW - 1 || !(ztable_[p] > 0.0f)) {
        std::fill_n(ab, 6, 0.0f);
      } else {
        const uint32_t bit = row_bit + column_bit_[std::size_t(x)];
        const uint8_t* sample = data + bit / 8;
        const uint32_t shift = bit % 8;
        float m[9];
        for (std::size_t i = 0; i < 9; ++i) {
          m[i] = lut[(load32(sample + i * kSubImageBytes) >> shift) & 0x7FF];
        }
        const float* trig = &trig_[6 * p];
        for (int k = 0; k < 3; ++k) {
          const float m0 = m[3 * k], m1 = m[3 * k + 1], m2 = m[3 * k + 2];
          if (m0 == kSaturatedMeasurement || m1 == kSaturatedMeasurement ||
              m2 == kSaturatedMeasurement) {
            ab[2 * k] = ab[2 * k + 1] = 0.0f;
            ir += 65535.0f;
            continue;
          }
          const float sum_cos = m0 + cos1 * m1 + cos2 * m2;
          const float sum_sin = sin1 * m1 + sin2 * m2;
          const float c = trig[2 * k], sn = trig[2 * k + 1];
          const float a = c * sum_cos - sn * sum_sin;
          const float b = -(sn * sum_cos + c * sum_sin);
          ab[2 * k] = a;
          ab[2 * k + 1] = b;
          ir += model::kAbMultiplier * std::sqrt(a * a + b * b);
        }
      }
      ir_row[kW - 1 - x] = std::min(ir * (model::kAbOutputMultiplier / 3.0f), 65535.0f);
      for (int k = 0; k < 3; ++k) {
        const float a = ab[2 * k], b = ab[2 * k + 1];
        const float m2 = a * a + b * b;
        s.mag2[3 * p + std::size_t(k)] = m2;
        s.inv_norm[3 * p + std::size_t(k)] = m2 > 0.0f ? 1.0f / std::sqrt(m2) : 0.0f;
      }
    }
  }

  // Bilateral filter (5.4) fused with stage 2 (5.5) and phase -> depth (5.6).
  static const RangeKernel range_kernel;
  const float gauss[9] = {kGaussCorner, kGaussEdge,   kGaussCorner, kGaussEdge,  kGaussCentre,
                          kGaussEdge,   kGaussCorner, kGaussEdge,   kGaussCorner};
  const std::ptrdiff_t offsets[9] = {-kW - 1, -kW, -kW + 1, -1, 0, 1, kW - 1, kW, kW + 1};
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const std::size_t p = std::size_t(y) * kW + std::size_t(x);
      float filtered[6];
      bool pass = true;
      const bool border = x == 0 || x == kW - 1 || y == 0 || y == kH - 1;
      if (!options_.bilateral_filter || border) {
        std::copy_n(&s.ab[6 * p], 6, filtered);
      } else {
        for (std::size_t k = 0; k < 3; ++k) {
          const float mag2_c = s.mag2[3 * p + k];
          if (!(mag2_c > 0.0f)) {  // libfreenect2's NaN normal: output 0, edge test fails
            filtered[2 * k] = filtered[2 * k + 1] = 0.0f;
            pass = false;
            continue;
          }
          const bool weak = mag2_c < kBilateralAbThreshold2;  // pure Gaussian, T = 0
          const float threshold = weak ? 0.0f : kBilateralAbThreshold2;
          const float a_c = s.ab[6 * p + 2 * k], b_c = s.ab[6 * p + 2 * k + 1];
          const float inv_c = s.inv_norm[3 * p + k];
          float sum_w = 0.0f, sum_a = 0.0f, sum_b = 0.0f, edge = 0.0f;
          bool nan_case = false;
          for (int q = 0; q < 9; ++q) {
            const std::size_t n = std::size_t(std::ptrdiff_t(p) + offsets[q]);
            const float a_q = s.ab[6 * n + 2 * k], b_q = s.ab[6 * n + 2 * k + 1];
            float w;
            if (q == 4) {
              w = gauss[4];
            } else {
              const float mag2_q = s.mag2[3 * n + k];
              if (!(mag2_q >= threshold))
                continue;
              if (!(mag2_q > 0.0f)) {  // zero neighbour of a weak centre: NaN in libfreenect2
                nan_case = true;
                break;
              }
              const float cosine = (a_c * a_q + b_c * b_q) * inv_c * s.inv_norm[3 * n + k];
              const float delta = 0.5f * (1.0f - cosine);
              w = weak ? gauss[q] : gauss[q] * range_kernel(delta);
              edge += delta;
            }
            sum_w += w;
            sum_a += w * a_q;
            sum_b += w * b_q;
          }
          if (nan_case || !(sum_w > 0.0f)) {
            filtered[2 * k] = filtered[2 * k + 1] = 0.0f;
            pass = false;
            continue;
          }
          filtered[2 * k] = sum_a / sum_w;
          filtered[2 * k + 1] = sum_b / sum_w;
          if (!(edge < kBilateralMaxEdge))
            pass = false;
        }
      }
      float ir_sum;
      const float phase = unwrappedPhase(filtered, ir_sum);
      s.z[p] = model::depthOfPhase(phase, xtable_[p], ztable_[p]);
      s.ir_sum[p] = ir_sum;
      s.edge_pass[p] = pass ? 1 : 0;
    }
  }

  // Edge-aware filter and range clip (5.7), un-mirrored into the output.
  for (int y = 0; y < kH; ++y) {
    float* depth_row = out.depth_mm.ptr<float>(y);
    for (int x = 0; x < kW; ++x) {
      const std::size_t p = std::size_t(y) * kW + std::size_t(x);
      const float z = s.z[p];
      float result = z;
      if (options_.edge_aware_filter) {
        if (z < options_.min_depth_mm || z > options_.max_depth_mm) {
          result = 0.0f;
        } else if (x > 0 && x < kW - 1 && y > 0 && y < kH - 1) {
          float sum = 0.0f, sum2 = 0.0f, z_min = z, z_max = z;
          for (int q = 0; q < 9; ++q) {
            const std::size_t n = std::size_t(std::ptrdiff_t(p) + offsets[q]);
            const float v = s.ir_sum[n];
            sum += v;
            sum2 += v * v;
            if (q != 4 && s.edge_pass[n] && s.z[n] > 0.0f) {
              z_min = std::min(z_min, s.z[n]);
              z_max = std::max(z_max, s.z[n]);
            }
          }
          const float sigma = std::sqrt(std::max(0.0f, 9.0f * sum2 - sum * sum)) / 9.0f /
                              std::max(sum / 9.0f, kEdgeAbAvgMinValue);
          const float d1 = std::abs(z - z_min), d2 = std::abs(z - z_max);
          const float d_avg = 0.5f * (d1 + d2), d_max = std::max(d1, d2);
          const bool reject = z > 0.0f && sigma >= kEdgeAbStdDevThreshold && d1 > kEdgeCloseDelta &&
                              d2 > kEdgeFarDelta && d_max > kEdgeMaxDelta && d_avg > kEdgeAvgDelta;
          result = (!reject && s.edge_pass[p]) ? z : 0.0f;
        }
      }
      depth_row[kW - 1 - x] = result;
    }
  }
}

}  // namespace lenslet::kinect2

#include "pipeline/kinect2/depth_decoder.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "pipeline/core/cpu_features.h"
#include "pipeline/kinect2/depth_model.h"

// x86-64: the loops are compiled twice, for baseline x86-64 (SSE2) and for
// AVX2 + FMA (the x86-64-v3 level), and the constructor picks one from the
// CPU's features. An explicit choice, not an ifunc: tests can run both on
// one machine, and it works under TSan, whose runtime is not up when the
// loader runs ifunc resolvers.
#if defined(__x86_64__) && defined(__GNUC__)
#define LENSLET_DECODER_HAS_AVX2 1
#define LENSLET_TARGET_AVX2 __attribute__((target("avx2,fma,bmi,bmi2,lzcnt,movbe,f16c,popcnt")))
#else
#define LENSLET_DECODER_HAS_AVX2 0
#endif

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

// The bilateral range kernel exp(-1.442695 * E * delta), delta in [0, 1],
// without a libm call so that the loop vectorises: 2^t = 2^i * 2^f with
// 2^f = sqrt(2) * e^((f - 1/2) ln 2) from its Taylor series to degree 4
// (relative error < 5e-5, ample for filter weights). 24 exp() a pixel would otherwise cost more
// than the rest of the decoder.
[[gnu::always_inline]] inline float rangeKernel(float delta) {
  constexpr float kScale = -1.442695f * kBilateralExp * 1.44269504f;  // to a power of two
  const float clamped = delta < 0.0f ? 0.0f : (delta > 1.0f ? 1.0f : delta);
  const float t = kScale * clamped + 12.0f;  // in [1.5, 12]
  const int i = int(t);
  const float x = (t - float(i) - 0.5f) * 0.69314718f;
  const float e = 1.0f + x * (1.0f + x * (0.5f + x * (1.0f / 6 + x * (1.0f / 24))));
  const float power = std::bit_cast<float>((i - 12 + 127) << 23);
  return 1.41421356f * e * power;
}

// floor() for |v| < 2^31 that vectorises without SSE4.1.
inline float floorFast(float v) {
  const float truncated = float(int(v));
  return truncated > v ? truncated - 1.0f : truncated;
}

// atan2 folded into [0, 2pi), with a minimax polynomial for atan on [0, 1]
// (Abramowitz & Stegun 4.4.49, |error| < 1e-5 rad, i.e. < 0.01 mm of depth
// per group); branch-free so that it vectorises: three std::atan2 a pixel
// would be a third of the frame budget. A zero vector gives 0 (5.5).
inline float phaseOf(float b, float a) {
  const float ax = std::abs(a), ay = std::abs(b);
  const float hi = std::max(ax, ay), lo = std::min(ax, ay);
  const float t = lo / (hi > 0.0f ? hi : 1.0f), t2 = t * t;
  float r = t * (0.9998660f +
                 t2 * (-0.3302995f + t2 * (0.1801410f + t2 * (-0.0851330f + t2 * 0.0208351f))));
  r = ay > ax ? 0.5f * kPi - r : r;
  r = a < 0.0f ? kPi - r : r;
  r = b < 0.0f ? kTwoPi - r : r;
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

constexpr float kMinConfidence2 = kMinDealiasConfidence * kMinDealiasConfidence;
constexpr float kMaxConfidence2 = kMaxDealiasConfidence * kMaxDealiasConfidence;

// 5.5 step 8 for a residual between the two clamps: gamma from the largest
// amplitude (the default slope is negative).
inline bool confident(float amp_max, float norm2) {
  float gamma = std::exp(
      3.321928f * (0.301030f * kAbConfidenceSlope * std::log(amp_max) + kAbConfidenceOffset));
  gamma = std::clamp(gamma, kMinDealiasConfidence, kMaxDealiasConfidence);
  return gamma * gamma >= norm2;
}

// The range-kernel terms between a pixel and its neighbours are symmetric,
// so each pair is evaluated once: for the pixels of one row, with the
// neighbour to the east and the three below (SW, S, SE).
enum PairDirection { kEast, kSouthWest, kSouth, kSouthEast };
struct PairRow {
  float delta[4][kW];   // (1 - n_p . n_q) / 2
  float kernel[4][kW];  // exp(-1.442695 * E * delta)
};

// a, b, inv_norm point at row r of their planes; r + 1 must exist.
[[gnu::always_inline]] inline void pairRow(const float* __restrict a, const float* __restrict b,
                                           const float* __restrict inv_norm, PairRow& out) {
  constexpr std::ptrdiff_t w = kW;
  const auto pair = [&](PairDirection direction, std::ptrdiff_t from, std::ptrdiff_t to,
                        std::ptrdiff_t offset) {
    float* __restrict delta = out.delta[direction];
    float* __restrict kernel = out.kernel[direction];
    for (std::ptrdiff_t x = from; x < to; ++x) {
      const std::ptrdiff_t n = x + offset;
      const float d = 0.5f - 0.5f * (a[x] * a[n] + b[x] * b[n]) * inv_norm[x] * inv_norm[n];
      delta[x] = d;
      kernel[x] = rangeKernel(d);
    }
  };
  pair(kEast, 0, kW - 1, 1);
  pair(kSouthWest, 1, kW, w - 1);
  pair(kSouth, 0, kW, w);
  pair(kSouthEast, 0, kW - 1, w + 1);
}

// One row of the bilateral filter (5.4) for one group, interior columns
// 1..510. Planes a, b hold rows y-1, y, y+1 at offsets -w, 0, +w; above and
// here are the pair terms of rows y-1 and y. Writes the filtered (a, b) and
// clears pass[x] where the edge test fails. Branch-free (bitwise &, | on the
// conditions) so that GCC vectorises it.
[[gnu::always_inline]] inline void bilateralRow(const float* __restrict a,
                                                const float* __restrict b, const PairRow& above,
                                                const PairRow& here, float* __restrict out_a,
                                                float* __restrict out_b, float* __restrict pass) {
  constexpr std::ptrdiff_t w = kW;
  for (std::ptrdiff_t x = 1; x < kW - 1; ++x) {
    const float a_c = a[x], b_c = b[x];
    const float mag2_c = a_c * a_c + b_c * b_c;
    const bool weak = mag2_c < kBilateralAbThreshold2;  // pure Gaussian average, T = 0
    const float threshold = weak ? 0.0f : kBilateralAbThreshold2;
    // libfreenect2's NaN cases: a zero centre, or a zero neighbour of a weak
    // centre, give output 0 and a failed edge test.
    bool nan_case = mag2_c <= 0.0f;
    float sum_w = kGaussCentre, sum_a = kGaussCentre * a_c, sum_b = kGaussCentre * b_c;
    float edge = 0.0f;
    const auto neighbour = [&](std::ptrdiff_t n, float delta, float kernel, float gauss) {
      const float a_q = a[n], b_q = b[n];
      const float mag2_q = a_q * a_q + b_q * b_q;
      const bool used = mag2_q >= threshold;
      nan_case = nan_case | (used & (mag2_q <= 0.0f));
      const float weight = used ? gauss * (weak ? 1.0f : kernel) : 0.0f;
      edge += used ? delta : 0.0f;
      sum_w += weight;
      sum_a += weight * a_q;
      sum_b += weight * b_q;
    };
    neighbour(x - w - 1, above.delta[kSouthEast][x - 1], above.kernel[kSouthEast][x - 1],
              kGaussCorner);
    neighbour(x - w, above.delta[kSouth][x], above.kernel[kSouth][x], kGaussEdge);
    neighbour(x - w + 1, above.delta[kSouthWest][x + 1], above.kernel[kSouthWest][x + 1],
              kGaussCorner);
    neighbour(x - 1, here.delta[kEast][x - 1], here.kernel[kEast][x - 1], kGaussEdge);
    neighbour(x + 1, here.delta[kEast][x], here.kernel[kEast][x], kGaussEdge);
    neighbour(x + w - 1, here.delta[kSouthWest][x], here.kernel[kSouthWest][x], kGaussCorner);
    neighbour(x + w, here.delta[kSouth][x], here.kernel[kSouth][x], kGaussEdge);
    neighbour(x + w + 1, here.delta[kSouthEast][x], here.kernel[kSouthEast][x], kGaussCorner);
    const float inv_w = 1.0f / sum_w;
    out_a[x] = nan_case ? 0.0f : sum_a * inv_w;
    out_b[x] = nan_case ? 0.0f : sum_b * inv_w;
    const bool ok = (!nan_case) & (edge < kBilateralMaxEdge);
    pass[x] = ok ? pass[x] : 0.0f;
  }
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

// Per-frame working planes (device coordinates, row-major), reused.
struct DepthDecoder::Scratch {
  // Stage 1 per group: a, b and 1/|(a, b)| (0 for a zero vector).
  std::array<std::vector<float>, 3> a, b, inv_norm;
  std::vector<float> z, ir_sum;  // raw depth (5.6) and summed amplitude (5.5)
  std::vector<float> ambiguous;  // 1 where the dealiasing needs gamma (5.5 step 8)
  std::vector<float> edge_pass;  // bilateral edge test: 1 passed, 0 failed
  // Per group: the pair terms of the previous and the current row.
  std::array<std::array<PairRow, 2>, 3> pairs;
  Scratch() {
    for (int k = 0; k < 3; ++k) {
      a[k].resize(kPixels);
      b[k].resize(kPixels);
      inv_norm[k].resize(kPixels);
    }
    z.resize(kPixels);
    ir_sum.resize(kPixels);
    ambiguous.resize(kPixels);
    edge_pass.resize(kPixels);
  }
};

DepthDecoder::DepthDecoder(const DepthCameraParams& params, const P0Tables& p0,
                           DepthDecoderOptions options, double p0_phase_scale)
    : options_(options), scratch_(std::make_unique<Scratch>()) {
  if (!decoderLoopsAvailable(options.loops)) {
    throw std::invalid_argument("DepthDecoder: the AVX2 loops need a CPU with AVX2 and FMA");
  }
  loops_ = options.loops != DecoderLoops::Auto         ? options.loops
           : decoderLoopsAvailable(DecoderLoops::Avx2) ? DecoderLoops::Avx2
                                                       : DecoderLoops::Baseline;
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
      trig_[2 * k * kPixels + p] = float(model::kAbMultiplierPerFrq[k] * std::cos(theta));
      trig_[(2 * k + 1) * kPixels + p] = float(model::kAbMultiplierPerFrq[k] * std::sin(theta));
    }
  }
  for (int x = 0; x < kW; ++x) {
    column_bit_[std::size_t(x)] = uint32_t(11 * slotOfColumn(x));
  }
  valid_.resize(kPixels);
  for (std::size_t p = 0; p < kPixels; ++p) {
    const int x = int(p % kW);
    valid_[p] = (x > 0 && x < kW - 1 && ztable_[p] > 0.0f) ? 1.0f : 0.0f;  // 4.4, 5.3
  }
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

bool decoderLoopsAvailable(DecoderLoops loops) {
  if (loops != DecoderLoops::Avx2) {
    return true;
  }
  return LENSLET_DECODER_HAS_AVX2 && cpuHasAvx2Fma();
}

[[gnu::always_inline]] inline void DepthDecoder::decodeLoops(std::span<const uint8_t> raw,
                                                             Scratch& s, DecodedDepth& out) const {
  const std::array<float, 2048>& lut = measurementTable();
  const float cos1 = std::cos(model::kPhaseStepRad[1]), sin1 = std::sin(model::kPhaseStepRad[1]);
  const float cos2 = std::cos(model::kPhaseStepRad[2]), sin2 = std::sin(model::kPhaseStepRad[2]);
  const uint8_t* data = raw.data();
  float m[9][kW];  // one row of the nine measurements, by device column
  float row[kW];   // one output row before un-mirroring

  // Stage 1 (5.3): nine measurements -> (a, b) per group, and the IR output.
  for (int y = 0; y < kH; ++y) {
    const uint32_t row_bit = uint32_t(streamRowOfOutputRow(y)) * uint32_t(kDepthRowBytes) * 8;
    for (int i = 0; i < 9; ++i) {
      const uint8_t* sub = data + std::size_t(i) * kSubImageBytes;
      for (int x = 0; x < kW; ++x) {
        const uint32_t bit = row_bit + column_bit_[std::size_t(x)];
        m[i][x] = lut[(load32(sub + bit / 8) >> (bit % 8)) & 0x7FF];
      }
    }
    const std::size_t base = std::size_t(y) * kW;
    const float* __restrict valid = &valid_[base];
    for (int x = 0; x < kW; ++x)
      row[x] = 0.0f;
    for (int k = 0; k < 3; ++k) {
      float* __restrict out_a = &s.a[k][base];
      float* __restrict out_b = &s.b[k][base];
      float* __restrict out_inv = &s.inv_norm[k][base];
      const float* __restrict m0 = m[3 * k];
      const float* __restrict m1 = m[3 * k + 1];
      const float* __restrict m2 = m[3 * k + 2];
      const float* __restrict cos_theta = &trig_[2 * std::size_t(k) * kPixels + base];
      const float* __restrict sin_theta = &trig_[(2 * std::size_t(k) + 1) * kPixels + base];
      for (int x = 0; x < kW; ++x) {
        const bool saturated = (m0[x] == kSaturatedMeasurement) | (m1[x] == kSaturatedMeasurement) |
                               (m2[x] == kSaturatedMeasurement);
        const bool use = (valid[x] > 0.0f) & !saturated;
        const float sum_cos = m0[x] + cos1 * m1[x] + cos2 * m2[x];
        const float sum_sin = sin1 * m1[x] + sin2 * m2[x];
        const float c = cos_theta[x], sn = sin_theta[x];
        const float a = use ? c * sum_cos - sn * sum_sin : 0.0f;
        const float b = use ? -(sn * sum_cos + c * sum_sin) : 0.0f;
        const float mag2 = a * a + b * b;
        const float mag = std::sqrt(mag2);
        out_a[x] = a;
        out_b[x] = b;
        const float inv = 1.0f / std::max(mag, 1e-30f);
        out_inv[x] = mag2 > 0.0f ? inv : 0.0f;
        const float amplitude = saturated ? 65535.0f : model::kAbMultiplier * mag;
        row[x] += valid[x] > 0.0f ? amplitude : 0.0f;
      }
    }
    float* ir_row = out.ir.ptr<float>(y);
    for (int x = 0; x < kW; ++x) {
      ir_row[kW - 1 - x] = std::min(row[x] * (model::kAbOutputMultiplier / 3.0f), 65535.0f);
    }
  }

  // Bilateral filter (5.4), stage 2 (5.5) and phase -> depth (5.6), by row.
  float fa[3][kW], fb[3][kW];
  for (int y = 0; y < kH; ++y) {
    const std::size_t base = std::size_t(y) * kW;
    float* __restrict pass = &s.edge_pass[base];
    const bool filter_row = options_.bilateral_filter && y > 0 && y < kH - 1;
    for (int x = 0; x < kW; ++x)
      pass[x] = 1;
    for (int k = 0; k < 3; ++k) {
      std::copy_n(&s.a[k][base], kW, fa[k]);  // border columns pass through
      std::copy_n(&s.b[k][base], kW, fb[k]);
      if (filter_row) {
        // Pair terms of row y (and, at the first row, of row 0), rolling.
        PairRow& above = s.pairs[k][std::size_t(y - 1) % 2];
        PairRow& here = s.pairs[k][std::size_t(y) % 2];
        if (y == 1) {
          pairRow(&s.a[k][0], &s.b[k][0], &s.inv_norm[k][0], above);
        }
        pairRow(&s.a[k][base], &s.b[k][base], &s.inv_norm[k][base], here);
        bilateralRow(&s.a[k][base], &s.b[k][base], above, here, fa[k], fb[k], pass);
      }
    }
    const float* __restrict xt = &xtable_[base];
    const float* __restrict zt = &ztable_[base];
    float* __restrict z_out = &s.z[base];
    float* __restrict ir_sum_out = &s.ir_sum[base];
    float* __restrict ambiguous = &s.ambiguous[base];
    for (int x = 0; x < kW; ++x) {
      const float amp0 =
          model::kAbMultiplier * std::sqrt(fa[0][x] * fa[0][x] + fb[0][x] * fb[0][x]);
      const float amp1 =
          model::kAbMultiplier * std::sqrt(fa[1][x] * fa[1][x] + fb[1][x] * fb[1][x]);
      const float amp2 =
          model::kAbMultiplier * std::sqrt(fa[2][x] * fa[2][x] + fb[2][x] * fb[2][x]);
      const float ir_sum = amp0 + amp1 + amp2;
      const bool bright = (std::min(std::min(amp0, amp1), amp2) >= model::kIndividualAbThreshold) &
                          (ir_sum >= model::kAbThreshold);
      // 5.5: positions in 0.625 m units modulo 3, 15 and 2, then unwrapping.
      const float t0 = phaseOf(fb[0][x], fa[0][x]) * (3.0f / kTwoPi);
      const float t1 = phaseOf(fb[1][x], fa[1][x]) * (15.0f / kTwoPi);
      const float t2 = phaseOf(fb[2][x], fa[2][x]) * (2.0f / kTwoPi);
      const float t5 = 3.0f * floorFast((t1 - t0) * 0.333333f + 0.5f) + t0;
      const float d = std::abs(t5 - t2);
      const float rho = d - 2.0f * floorFast(d * 0.5f);  // |t5 - t2| mod 2
      const bool odd = (rho > 0.5f) & (rho < 1.5f);      // one more group-1 period
      float t6 = odd ? t5 + 15.0f : t5;
      float t7 = odd ? t1 + 15.0f : t1;
      const float t8 = 0.5f * (2.0f * floorFast((t6 - t2) * 0.5f + 0.5f) + t2);
      t6 *= 0.333333f;
      t7 *= 0.066667f;
      const float t9 = t6 + t7 + t8;
      const float t10 = t9 < 0.0f ? 0.0f : 0.333333f * t9;
      // Consistency: the cycle counts crossed with the unit frequency vector.
      const float big6 = kTwoPi * t6, big7 = kTwoPi * t7, big8 = kTwoPi * t8;
      const float e8 = 0.826977f * big7 - 0.110264f * big8;
      const float e6 = 0.551318f * big8 - 0.826977f * big6;
      const float e7 = 0.110264f * big6 - 0.551318f * big7;
      const float norm2 = e6 * e6 + e7 * e7 + e8 * e8;
      // Below the smallest confidence it always passes, above the largest
      // never; in between the (rare) pixel is settled below with gamma.
      const bool between = bright & (norm2 > kMinConfidence2) & (norm2 <= kMaxConfidence2);
      const float phase = (bright & (norm2 <= kMinConfidence2)) ? t10 : 0.0f;
      ambiguous[x] = between ? norm2 : 0.0f;
      z_out[x] = model::depthOfPhase(between ? t10 : phase, xt[x], zt[x]);
      ir_sum_out[x] = ir_sum;
    }
    for (int x = 0; x < kW; ++x) {
      if (ambiguous[x] > 0.0f) {
        const float amp_max =
            model::kAbMultiplier * std::sqrt(std::max({fa[0][x] * fa[0][x] + fb[0][x] * fb[0][x],
                                                       fa[1][x] * fa[1][x] + fb[1][x] * fb[1][x],
                                                       fa[2][x] * fa[2][x] + fb[2][x] * fb[2][x]}));
        if (!confident(amp_max, ambiguous[x]))
          z_out[x] = 0.0f;
      }
    }
  }

  // Edge-aware filter and range clip (5.7), un-mirrored into the output.
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int y = 0; y < kH; ++y) {
    const std::size_t base = std::size_t(y) * kW;
    const float* __restrict z = &s.z[base];
    if (!options_.edge_aware_filter) {
      std::copy_n(z, kW, row);
    } else if (y == 0 || y == kH - 1) {
      for (int x = 0; x < kW; ++x) {
        row[x] = ((z[x] < options_.min_depth_mm) | (z[x] > options_.max_depth_mm)) ? 0.0f : z[x];
      }
    } else {
      const float* __restrict ir = &s.ir_sum[base];
      const float* __restrict pass = &s.edge_pass[base];
      constexpr std::ptrdiff_t w = kW;
      constexpr std::ptrdiff_t offsets[8] = {-w - 1, -w, -w + 1, -1, 1, w - 1, w, w + 1};
      for (std::ptrdiff_t x = 1; x < kW - 1; ++x) {
        const float zc = z[x];
        float sum = ir[x], sum2 = ir[x] * ir[x], z_min = zc, z_max = zc;
        for (int q = 0; q < 8; ++q) {
          const std::ptrdiff_t n = x + offsets[q];
          sum += ir[n];
          sum2 += ir[n] * ir[n];
          const bool usable = (pass[n] > 0.0f) & (z[n] > 0.0f);  // the edge-tested depth > 0
          z_min = std::min(z_min, usable ? z[n] : kInf);
          z_max = std::max(z_max, usable ? z[n] : -kInf);
        }
        const float sigma = std::sqrt(std::max(0.0f, 9.0f * sum2 - sum * sum)) / 9.0f /
                            std::max(sum / 9.0f, kEdgeAbAvgMinValue);
        const float d1 = std::abs(zc - z_min), d2 = std::abs(zc - z_max);
        const float d_avg = 0.5f * (d1 + d2), d_max = std::max(d1, d2);
        const bool reject = (zc > 0.0f) & (sigma >= kEdgeAbStdDevThreshold) &
                            (d1 > kEdgeCloseDelta) & (d2 > kEdgeFarDelta) &
                            (d_max > kEdgeMaxDelta) & (d_avg > kEdgeAvgDelta);
        const bool in_range = (zc >= options_.min_depth_mm) & (zc <= options_.max_depth_mm);
        row[x] = (in_range & !reject & (pass[x] > 0.0f)) ? zc : 0.0f;
      }
      // Border columns: range clip only (both are always 0 anyway).
      row[0] = (z[0] < options_.min_depth_mm || z[0] > options_.max_depth_mm) ? 0.0f : z[0];
      row[kW - 1] = (z[kW - 1] < options_.min_depth_mm || z[kW - 1] > options_.max_depth_mm)
                        ? 0.0f
                        : z[kW - 1];
    }
    float* depth_row = out.depth_mm.ptr<float>(y);
    for (int x = 0; x < kW; ++x)
      depth_row[kW - 1 - x] = row[x];
  }
}

void DepthDecoder::decodeInto(std::span<const uint8_t> raw, Scratch& s, DecodedDepth& out) const {
  if (loops_ == DecoderLoops::Avx2) {
    decodeIntoAvx2(raw, s, out);
  } else {
    decodeIntoBaseline(raw, s, out);
  }
}

void DepthDecoder::decodeIntoBaseline(std::span<const uint8_t> raw, Scratch& s,
                                      DecodedDepth& out) const {
  decodeLoops(raw, s, out);
}

#if LENSLET_DECODER_HAS_AVX2
LENSLET_TARGET_AVX2 void DepthDecoder::decodeIntoAvx2(std::span<const uint8_t> raw, Scratch& s,
                                                      DecodedDepth& out) const {
  decodeLoops(raw, s, out);
}
#else
void DepthDecoder::decodeIntoAvx2(std::span<const uint8_t> raw, Scratch& s,
                                  DecodedDepth& out) const {
  decodeLoops(raw, s, out);
}
#endif

}  // namespace lenslet::kinect2

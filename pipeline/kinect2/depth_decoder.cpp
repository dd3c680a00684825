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
// A lambda inside the loops must be inlined: one left out of line is built
// for baseline x86-64 and called per pixel from the AVX2 loop, unvectorised.
#define LENSLET_INLINE_LAMBDA __attribute__((always_inline))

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
[[gnu::always_inline]] inline float floorFast(float v) {
  const float truncated = float(int(v));
  return truncated > v ? truncated - 1.0f : truncated;
}

// atan2 folded into [0, 2pi), with a minimax polynomial for atan on [0, 1]
// (Abramowitz & Stegun 4.4.49, |error| < 1e-5 rad, i.e. < 0.01 mm of depth
// per group); branch-free so that it vectorises: three std::atan2 a pixel
// would be a third of the frame budget. A zero vector gives 0 (5.5).
[[gnu::always_inline]] inline float phaseOf(float b, float a) {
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

[[gnu::always_inline]] inline uint64_t load64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, sizeof v);
  return v;  // little-endian host (static_assert in device_params.cpp)
}

// The 512 11-bit codes of one 704-byte stream row, in storage-slot order.
// Eight slots are 88 bits, 11 bytes: slots 0-4 lie in the 64 bits from the
// group's first byte, slots 5-7 in the 64 bits from its fourth, so no load
// reaches past the row. Sequential loads and constant shifts, where a
// per-column bit offset needed a gather.
[[gnu::always_inline]] inline void unpackStreamRow(const uint8_t* __restrict row,
                                                   uint16_t* __restrict codes) {
  for (int g = 0; g < kW / 8; ++g) {
    const uint8_t* p = row + 11 * g;
    const uint64_t lo = load64(p), hi = load64(p + 3);  // bits 0-63 and 24-87
    uint16_t* c = codes + 8 * g;
    c[0] = uint16_t(lo & 0x7FF);
    c[1] = uint16_t((lo >> 11) & 0x7FF);
    c[2] = uint16_t((lo >> 22) & 0x7FF);
    c[3] = uint16_t((lo >> 33) & 0x7FF);
    c[4] = uint16_t((lo >> 44) & 0x7FF);
    c[5] = uint16_t((hi >> 31) & 0x7FF);
    c[6] = uint16_t((hi >> 42) & 0x7FF);
    c[7] = uint16_t(hi >> 53);
  }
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

// The planes of one frequency group, one row each.
struct GroupRow {
  const float* __restrict a;
  const float* __restrict b;
  const float* __restrict inv_norm;
};

// The pair terms of row r (`here`) with its east neighbour and the three
// below it (`below`, row r + 1).
[[gnu::always_inline]] inline void pairRow(const GroupRow& here, const GroupRow& below,
                                           PairRow& out) {
  const auto pair = [&](PairDirection direction, const GroupRow& other, std::ptrdiff_t from,
                        std::ptrdiff_t to, std::ptrdiff_t offset) LENSLET_INLINE_LAMBDA {
    float* __restrict delta = out.delta[direction];
    float* __restrict kernel = out.kernel[direction];
    for (std::ptrdiff_t x = from; x < to; ++x) {
      const std::ptrdiff_t n = x + offset;
      const float d = 0.5f - 0.5f * (here.a[x] * other.a[n] + here.b[x] * other.b[n]) *
                                 here.inv_norm[x] * other.inv_norm[n];
      delta[x] = d;
      kernel[x] = rangeKernel(d);
    }
  };
  pair(kEast, here, 0, kW - 1, 1);
  pair(kSouthWest, below, 1, kW, -1);
  pair(kSouth, below, 0, kW, 0);
  pair(kSouthEast, below, 0, kW - 1, 1);
}

// One row of the bilateral filter (5.4) for one group, interior columns
// 1..510, from rows y-1, y, y+1 of its planes; above and here are the pair
// terms of rows y-1 and y. Writes the filtered (a, b) and clears pass[x]
// where the edge test fails. Branch-free (bitwise &, | on the conditions) so
// that GCC vectorises it.
[[gnu::always_inline]] inline void bilateralRow(const GroupRow& up, const GroupRow& mid,
                                                const GroupRow& down, const PairRow& above,
                                                const PairRow& here, float* __restrict out_a,
                                                float* __restrict out_b, float* __restrict pass) {
  for (std::ptrdiff_t x = 1; x < kW - 1; ++x) {
    const float a_c = mid.a[x], b_c = mid.b[x];
    const float mag2_c = a_c * a_c + b_c * b_c;
    const bool weak = mag2_c < kBilateralAbThreshold2;  // pure Gaussian average, T = 0
    const float threshold = weak ? 0.0f : kBilateralAbThreshold2;
    // libfreenect2's NaN cases: a zero centre, or a zero neighbour of a weak
    // centre, give output 0 and a failed edge test.
    bool nan_case = mag2_c <= 0.0f;
    float sum_w = kGaussCentre, sum_a = kGaussCentre * a_c, sum_b = kGaussCentre * b_c;
    float edge = 0.0f;
    const auto neighbour = [&](const GroupRow& row, std::ptrdiff_t n, float delta, float kernel,
                               float gauss) LENSLET_INLINE_LAMBDA {
      const float a_q = row.a[n], b_q = row.b[n];
      const float mag2_q = a_q * a_q + b_q * b_q;
      const bool used = mag2_q >= threshold;
      nan_case = nan_case | (used & (mag2_q <= 0.0f));
      const float weight = used ? gauss * (weak ? 1.0f : kernel) : 0.0f;
      edge += used ? delta : 0.0f;
      sum_w += weight;
      sum_a += weight * a_q;
      sum_b += weight * b_q;
    };
    neighbour(up, x - 1, above.delta[kSouthEast][x - 1], above.kernel[kSouthEast][x - 1],
              kGaussCorner);
    neighbour(up, x, above.delta[kSouth][x], above.kernel[kSouth][x], kGaussEdge);
    neighbour(up, x + 1, above.delta[kSouthWest][x + 1], above.kernel[kSouthWest][x + 1],
              kGaussCorner);
    neighbour(mid, x - 1, here.delta[kEast][x - 1], here.kernel[kEast][x - 1], kGaussEdge);
    neighbour(mid, x + 1, here.delta[kEast][x], here.kernel[kEast][x], kGaussEdge);
    neighbour(down, x - 1, here.delta[kSouthWest][x], here.kernel[kSouthWest][x], kGaussCorner);
    neighbour(down, x, here.delta[kSouth][x], here.kernel[kSouth][x], kGaussEdge);
    neighbour(down, x + 1, here.delta[kSouthEast][x], here.kernel[kSouthEast][x], kGaussCorner);
    const float inv_w = 1.0f / sum_w;
    out_a[x] = nan_case ? 0.0f : sum_a * inv_w;
    out_b[x] = nan_case ? 0.0f : sum_b * inv_w;
    const bool ok = (!nan_case) & (edge < kBilateralMaxEdge);
    pass[x] = ok ? pass[x] : 0.0f;
  }
}

// What the loops read from the decoder (per-pixel tables, options).
struct DecoderTables {
  const float* trig;    // DepthDecoder::trig_
  const float* valid;   // DepthDecoder::valid_
  const float* xtable;  // DepthDecoder::xtable_
  const float* ztable;
  DepthDecoderOptions options;
};

// Per-frame working rows (device coordinates), reused. The frame goes
// through the stages row by row, each stage a row behind the one before, so
// that only the three most recent rows of each stage are kept (row y in
// slot y % 3): they stay in cache, where whole planes went out to memory
// and back.
struct DecoderRows {
  // Stage 1 per group: a, b and 1/|(a, b)| (0 for a zero vector).
  std::array<std::array<float, 3 * kW>, 3> a, b, inv_norm;
  std::array<float, 3 * kW> z, ir_sum;  // raw depth (5.6) and summed amplitude (5.5)
  std::array<float, 3 * kW> edge_pass;  // bilateral edge test: 1 passed, 0 failed
  // Per group: the pair terms of the previous and the current row.
  std::array<std::array<PairRow, 2>, 3> pairs;
  // One row's temporaries.
  float m[9][kW];              // the nine measurements, by device column
  float row[kW];               // an output row before un-mirroring
  uint16_t codes[kW];          // one stream row of one sub-image, by storage slot
  float fa[3][kW], fb[3][kW];  // filtered (a, b) per group
  float ambiguous[kW];         // > 0 where the dealiasing needs gamma (5.5 step 8)

  static std::size_t slot(int y) { return std::size_t(y % 3) * kW; }
  GroupRow group(int k, int y) const {
    return {&a[k][slot(y)], &b[k][slot(y)], &inv_norm[k][slot(y)]};
  }
};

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
  DecoderRows rows;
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
  unconverged_ = xz.unconverged;  // reported by the caller (pipeline code does not log)
  trig_.resize(6 * kPixels);
  for (std::size_t p = 0; p < kPixels; ++p) {
    for (std::size_t k = 0; k < 3; ++k) {
      const double theta = -p0_phase_scale * double(p0.table[k][p]);
      trig_[2 * k * kPixels + p] = float(model::kAbMultiplierPerFrq[k] * std::cos(theta));
      trig_[(2 * k + 1) * kPixels + p] = float(model::kAbMultiplierPerFrq[k] * std::sin(theta));
    }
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
    const auto own = std::make_unique<Scratch>();  // too large for a thread's stack
    decodeInto(raw_frame, *own, out);
  }
  return out;
}

bool decoderLoopsAvailable(DecoderLoops loops) {
  if (loops != DecoderLoops::Avx2) {
    return true;
  }
  return LENSLET_DECODER_HAS_AVX2 && cpuHasAvx2Fma();
}

namespace {

// Stage 1 (5.3) of one group over one row: its three measurements -> (a, b),
// 1/|(a, b)|, and its amplitude added to the row's IR. A function of its own
// with restrict-qualified arguments: inside the stage, GCC did not vectorise
// this loop.
[[gnu::always_inline]] inline void stage1Group(
    const float* __restrict m0, const float* __restrict m1, const float* __restrict m2,
    const float* __restrict cos_theta, const float* __restrict sin_theta,
    const float* __restrict valid, float* __restrict out_a, float* __restrict out_b,
    float* __restrict out_inv, float* __restrict row) {
  const float cos1 = std::cos(model::kPhaseStepRad[1]), sin1 = std::sin(model::kPhaseStepRad[1]);
  const float cos2 = std::cos(model::kPhaseStepRad[2]), sin2 = std::sin(model::kPhaseStepRad[2]);
  for (int x = 0; x < kW; ++x) {
    const bool saturated = (m0[x] == kSaturatedMeasurement) | (m1[x] == kSaturatedMeasurement) |
                           (m2[x] == kSaturatedMeasurement);
    const bool use = (valid[x] > 0.0f) & !saturated;
    const float sum_cos = m0[x] + cos1 * m1[x] + cos2 * m2[x];
    const float sum_sin = sin1 * m1[x] + sin2 * m2[x];
    // A factor, not a select of the products: GCC left those selects
    // branchy (unvectorised). 0 times a finite product is a zero, maybe
    // -0, which every later step treats as 0.
    const float keep = use ? 1.0f : 0.0f;
    const float c = cos_theta[x], sn = sin_theta[x];
    const float a = keep * (c * sum_cos - sn * sum_sin);
    const float b = -keep * (sn * sum_cos + c * sum_sin);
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

// Stage 1 (5.3) of row y: nine measurements -> (a, b) per group, and the IR
// output.
[[gnu::always_inline]] inline void stage1Row(const DecoderTables& t, const uint8_t* data, int y,
                                             DecoderRows& r, DecodedDepth& out) {
  const std::array<float, 2048>& lut = measurementTable();
  float* __restrict row = r.row;
  const std::size_t row_byte = std::size_t(streamRowOfOutputRow(y)) * kDepthRowBytes;
  for (int i = 0; i < 9; ++i) {
    unpackStreamRow(data + std::size_t(i) * kSubImageBytes + row_byte, r.codes);
    // Device column 4q + j is storage slot q + 128 j.
    for (int q = 0; q < kW / 4; ++q) {
      for (int j = 0; j < 4; ++j) {
        r.m[i][4 * q + j] = lut[r.codes[q + 128 * j]];
      }
    }
  }
  const std::size_t base = std::size_t(y) * kW;
  const float* __restrict valid = &t.valid[base];
  for (int x = 0; x < kW; ++x)
    row[x] = 0.0f;
  for (int k = 0; k < 3; ++k) {
    float* __restrict out_a = &r.a[k][DecoderRows::slot(y)];
    float* __restrict out_b = &r.b[k][DecoderRows::slot(y)];
    float* __restrict out_inv = &r.inv_norm[k][DecoderRows::slot(y)];
    const float* __restrict m0 = r.m[3 * k];
    const float* __restrict m1 = r.m[3 * k + 1];
    const float* __restrict m2 = r.m[3 * k + 2];
    const float* __restrict cos_theta = &t.trig[2 * std::size_t(k) * kPixels + base];
    const float* __restrict sin_theta = &t.trig[(2 * std::size_t(k) + 1) * kPixels + base];
    stage1Group(m0, m1, m2, cos_theta, sin_theta, valid, out_a, out_b, out_inv, row);
  }
  float* ir_row = out.ir.ptr<float>(y);
  for (int x = 0; x < kW; ++x) {
    ir_row[kW - 1 - x] = std::min(row[x] * (model::kAbOutputMultiplier / 3.0f), 65535.0f);
  }
}

// Stage 2 of row y: bilateral filter (5.4), phase and unwrapping (5.5) and
// phase -> depth (5.6). Needs stage 1 of rows y - 1 .. y + 1.
[[gnu::always_inline]] inline void stage2Row(const DecoderTables& t, int y, DecoderRows& r) {
  const std::size_t base = std::size_t(y) * kW;
  float* __restrict pass = &r.edge_pass[DecoderRows::slot(y)];
  const bool filter_row = t.options.bilateral_filter && y > 0 && y < kH - 1;
  for (int x = 0; x < kW; ++x)
    pass[x] = 1;
  for (int k = 0; k < 3; ++k) {
    const GroupRow mid = r.group(k, y);
    std::copy_n(mid.a, kW, r.fa[k]);  // border columns pass through
    std::copy_n(mid.b, kW, r.fb[k]);
    if (filter_row) {
      // Pair terms of row y (and, at the first row, of row 0), rolling.
      PairRow& above = r.pairs[k][std::size_t(y - 1) % 2];
      PairRow& here = r.pairs[k][std::size_t(y) % 2];
      const GroupRow up = r.group(k, y - 1), down = r.group(k, y + 1);
      if (y == 1) {
        pairRow(up, mid, above);
      }
      pairRow(mid, down, here);
      bilateralRow(up, mid, down, above, here, r.fa[k], r.fb[k], pass);
    }
  }
  const float* __restrict xt = &t.xtable[base];
  const float* __restrict zt = &t.ztable[base];
  float* __restrict z_out = &r.z[DecoderRows::slot(y)];
  float* __restrict ir_sum_out = &r.ir_sum[DecoderRows::slot(y)];
  for (int x = 0; x < kW; ++x) {
    const float amp0 =
        model::kAbMultiplier * std::sqrt(r.fa[0][x] * r.fa[0][x] + r.fb[0][x] * r.fb[0][x]);
    const float amp1 =
        model::kAbMultiplier * std::sqrt(r.fa[1][x] * r.fa[1][x] + r.fb[1][x] * r.fb[1][x]);
    const float amp2 =
        model::kAbMultiplier * std::sqrt(r.fa[2][x] * r.fa[2][x] + r.fb[2][x] * r.fb[2][x]);
    const float ir_sum = amp0 + amp1 + amp2;
    const bool bright = (std::min(std::min(amp0, amp1), amp2) >= model::kIndividualAbThreshold) &
                        (ir_sum >= model::kAbThreshold);
    // 5.5: positions in 0.625 m units modulo 3, 15 and 2, then unwrapping.
    const float t0 = phaseOf(r.fb[0][x], r.fa[0][x]) * (3.0f / kTwoPi);
    const float t1 = phaseOf(r.fb[1][x], r.fa[1][x]) * (15.0f / kTwoPi);
    const float t2 = phaseOf(r.fb[2][x], r.fa[2][x]) * (2.0f / kTwoPi);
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
    r.ambiguous[x] = between ? norm2 : 0.0f;
    z_out[x] = model::depthOfPhase(between ? t10 : phase, xt[x], zt[x]);
    ir_sum_out[x] = ir_sum;
  }
  for (int x = 0; x < kW; ++x) {
    if (r.ambiguous[x] > 0.0f) {
      const float amp_max =
          model::kAbMultiplier *
          std::sqrt(std::max({r.fa[0][x] * r.fa[0][x] + r.fb[0][x] * r.fb[0][x],
                              r.fa[1][x] * r.fa[1][x] + r.fb[1][x] * r.fb[1][x],
                              r.fa[2][x] * r.fa[2][x] + r.fb[2][x] * r.fb[2][x]}));
      if (!confident(amp_max, r.ambiguous[x]))
        z_out[x] = 0.0f;
    }
  }
}

// Stage 3 of row y: edge-aware filter and range clip (5.7), un-mirrored into
// the output. Needs stage 2 of rows y - 1 .. y + 1.
[[gnu::always_inline]] inline void stage3Row(const DecoderTables& t, int y, DecoderRows& r,
                                             DecodedDepth& out) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float* __restrict row = r.row;
  const float* __restrict z = &r.z[DecoderRows::slot(y)];
  if (!t.options.edge_aware_filter) {
    std::copy_n(z, kW, row);
  } else if (y == 0 || y == kH - 1) {
    for (int x = 0; x < kW; ++x) {
      row[x] = ((z[x] < t.options.min_depth_mm) | (z[x] > t.options.max_depth_mm)) ? 0.0f : z[x];
    }
  } else {
    const float* __restrict ir = &r.ir_sum[DecoderRows::slot(y)];
    const float* __restrict pass = &r.edge_pass[DecoderRows::slot(y)];
    const float* __restrict z_up = &r.z[DecoderRows::slot(y - 1)];
    const float* __restrict z_down = &r.z[DecoderRows::slot(y + 1)];
    const float* __restrict ir_up = &r.ir_sum[DecoderRows::slot(y - 1)];
    const float* __restrict ir_down = &r.ir_sum[DecoderRows::slot(y + 1)];
    const float* __restrict pass_up = &r.edge_pass[DecoderRows::slot(y - 1)];
    const float* __restrict pass_down = &r.edge_pass[DecoderRows::slot(y + 1)];
    for (std::ptrdiff_t x = 1; x < kW - 1; ++x) {
      const float zc = z[x];
      float sum = ir[x], sum2 = ir[x] * ir[x], z_min = zc, z_max = zc;
      const auto neighbour = [&](const float* __restrict zr, const float* __restrict irr,
                                 const float* __restrict passr,
                                 std::ptrdiff_t n) LENSLET_INLINE_LAMBDA {
        sum += irr[n];
        sum2 += irr[n] * irr[n];
        const bool usable = (passr[n] > 0.0f) & (zr[n] > 0.0f);  // the edge-tested depth > 0
        z_min = std::min(z_min, usable ? zr[n] : kInf);
        z_max = std::max(z_max, usable ? zr[n] : -kInf);
      };
      neighbour(z_up, ir_up, pass_up, x - 1);
      neighbour(z_up, ir_up, pass_up, x);
      neighbour(z_up, ir_up, pass_up, x + 1);
      neighbour(z, ir, pass, x - 1);
      neighbour(z, ir, pass, x + 1);
      neighbour(z_down, ir_down, pass_down, x - 1);
      neighbour(z_down, ir_down, pass_down, x);
      neighbour(z_down, ir_down, pass_down, x + 1);
      const float sigma = std::sqrt(std::max(0.0f, 9.0f * sum2 - sum * sum)) / 9.0f /
                          std::max(sum / 9.0f, kEdgeAbAvgMinValue);
      const float d1 = std::abs(zc - z_min), d2 = std::abs(zc - z_max);
      const float d_avg = 0.5f * (d1 + d2), d_max = std::max(d1, d2);
      const bool reject = (zc > 0.0f) & (sigma >= kEdgeAbStdDevThreshold) & (d1 > kEdgeCloseDelta) &
                          (d2 > kEdgeFarDelta) & (d_max > kEdgeMaxDelta) & (d_avg > kEdgeAvgDelta);
      const bool in_range = (zc >= t.options.min_depth_mm) & (zc <= t.options.max_depth_mm);
      row[x] = (in_range & !reject & (pass[x] > 0.0f)) ? zc : 0.0f;
    }
    // Border columns: range clip only (both are always 0 anyway).
    row[0] = (z[0] < t.options.min_depth_mm || z[0] > t.options.max_depth_mm) ? 0.0f : z[0];
    row[kW - 1] = (z[kW - 1] < t.options.min_depth_mm || z[kW - 1] > t.options.max_depth_mm)
                      ? 0.0f
                      : z[kW - 1];
  }
  float* depth_row = out.depth_mm.ptr<float>(y);
  for (int x = 0; x < kW; ++x)
    depth_row[kW - 1 - x] = row[x];
}

// Each stage is its own function, built twice: for baseline x86-64 and for
// AVX2 + FMA. (Inlined all into one function, GCC left the stage 2 loop
// unvectorised.)
struct StageLoops {
  void (*stage1)(const DecoderTables&, const uint8_t*, int, DecoderRows&, DecodedDepth&);
  void (*stage2)(const DecoderTables&, int, DecoderRows&);
  void (*stage3)(const DecoderTables&, int, DecoderRows&, DecodedDepth&);
};

[[gnu::noinline]] void stage1Baseline(const DecoderTables& t, const uint8_t* data, int y,
                                      DecoderRows& r, DecodedDepth& out) {
  stage1Row(t, data, y, r, out);
}
[[gnu::noinline]] void stage2Baseline(const DecoderTables& t, int y, DecoderRows& r) {
  stage2Row(t, y, r);
}
[[gnu::noinline]] void stage3Baseline(const DecoderTables& t, int y, DecoderRows& r,
                                      DecodedDepth& out) {
  stage3Row(t, y, r, out);
}
constexpr StageLoops kBaselineLoops{stage1Baseline, stage2Baseline, stage3Baseline};

#if LENSLET_DECODER_HAS_AVX2
[[gnu::noinline]] LENSLET_TARGET_AVX2 void stage1Avx2(const DecoderTables& t, const uint8_t* data,
                                                      int y, DecoderRows& r, DecodedDepth& out) {
  stage1Row(t, data, y, r, out);
}
[[gnu::noinline]] LENSLET_TARGET_AVX2 void stage2Avx2(const DecoderTables& t, int y,
                                                      DecoderRows& r) {
  stage2Row(t, y, r);
}
[[gnu::noinline]] LENSLET_TARGET_AVX2 void stage3Avx2(const DecoderTables& t, int y, DecoderRows& r,
                                                      DecodedDepth& out) {
  stage3Row(t, y, r, out);
}
constexpr StageLoops kAvx2Loops{stage1Avx2, stage2Avx2, stage3Avx2};
#else
constexpr StageLoops kAvx2Loops = kBaselineLoops;
#endif

// Step k runs stage 1 on row k, stage 2 on row k - 1 and stage 3 on row k - 2.
void runStages(const StageLoops& loops, const DecoderTables& t, const uint8_t* data, DecoderRows& r,
               DecodedDepth& out) {
  for (int k = 0; k < kH + 2; ++k) {
    if (k < kH) {
      loops.stage1(t, data, k, r, out);
    }
    if (k >= 1 && k <= kH) {
      loops.stage2(t, k - 1, r);
    }
    if (k >= 2) {
      loops.stage3(t, k - 2, r, out);
    }
  }
}

}  // namespace

void DepthDecoder::decodeInto(std::span<const uint8_t> raw, Scratch& s, DecodedDepth& out) const {
  const DecoderTables tables{trig_.data(), valid_.data(), xtable_.data(), ztable_.data(), options_};
  runStages(loops_ == DecoderLoops::Avx2 ? kAvx2Loops : kBaselineLoops, tables, raw.data(), s.rows,
            out);
}

}  // namespace lenslet::kinect2

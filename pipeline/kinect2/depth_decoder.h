#pragma once
// Kinect v2 depth decoding (docs/spec/kinect2-usb.md §4.4-4.5 and 5): ten raw
// 11-bit sub-images -> depth in millimetres and IR amplitude.
//
// Stages: unpack and compand the nine used measurements, complex response per
// frequency group (5.3), optional joint bilateral filter (5.4), phase,
// amplitude and three-frequency unwrapping (5.5), phase -> depth with the
// emitter-offset correction (5.6), optional edge-aware filter with the range
// clip (5.7). Everything that depends only on the pixel (stream offsets, trig
// of the P0 offsets, x/z tables) is computed once at construction.
//
// Conventions:
// - Vertically, output row y reads stream row r(y) (4.4) and P0 row y.
// - The x/z tables are looked up at output row y (the OpenCL convention of
//   5.8), which matches how the depth intrinsics describe the output image
//   and how Registration uses them.
// - The device's image is mirrored horizontally; decode() un-mirrors at the
//   end, so output column x is device column 511 - x. Device columns 0 and
//   511 are never decoded, so output columns 0 and 511 are always 0.
// - P0 phase scale: libfreenect2's -pi * 0.000031 per unit by default.

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {

// Which build of the per-pixel loops runs: the same source compiled for
// baseline x86-64 (SSE2) and for AVX2 + FMA (x86-64-v3). Auto takes AVX2
// where the CPU has it; the others pin one, so that both can be tested on
// one machine.
enum class DecoderLoops { Auto, Baseline, Avx2 };
// Whether this build and CPU can run `loops` (Auto and Baseline: always).
bool decoderLoopsAvailable(DecoderLoops loops);

struct DepthDecoderOptions {
  bool bilateral_filter = true;
  bool edge_aware_filter = true;
  float min_depth_mm = 500;  // range clip, applied with the edge-aware filter only (5.7)
  float max_depth_mm = 4500;
  DecoderLoops loops = DecoderLoops::Auto;
};

// Radians of phase per unit of a P0 table entry: libfreenect2's (default)
// and the exact 2*pi/65536 of the cross-check (docs/spec/kinect2-usb.md §5.1, §8).
inline constexpr double kP0PhaseScaleLibfreenect2 = 3.14159265358979323846 * 0.000031;
inline constexpr double kP0PhaseScaleExact = 3.14159265358979323846 / 32768.0;

struct DecodedDepth {
  cv::Mat depth_mm;  // CV_32FC1, 424 x 512, 0 = invalid, un-mirrored
  cv::Mat ir;        // CV_32FC1, 424 x 512, 0..65535, un-mirrored
};

// The companding curve of 4.5: 11-bit code -> signed measurement; code 1024
// is the saturated value 32767.
inline constexpr int16_t kSaturatedMeasurement = 32767;
int16_t measurementOfCode(uint16_t code);

// The 11-bit code of storage slot `slot` (0..511) of one 704-byte stream row.
uint16_t unpackSlot(std::span<const uint8_t> row, int slot);
// Storage slot of device column x (4.4: four stripes of 128).
constexpr int slotOfColumn(int x) {
  return x / 4 + 128 * (x % 4);
}
// Stream row holding output row y (4.4).
constexpr int streamRowOfOutputRow(int y) {
  return y <= 211 ? y : 635 - y;
}

class DepthDecoder {
 public:
  DepthDecoder(const DepthCameraParams& params, const P0Tables& p0,
               DepthDecoderOptions options = {}, double p0_phase_scale = kP0PhaseScaleLibfreenect2);
  ~DepthDecoder();
  DepthDecoder(const DepthDecoder&) = delete;
  DepthDecoder& operator=(const DepthDecoder&) = delete;

  // raw_frame: the 10 sub-images (without footers) in subsequence order,
  // kRawDepthFrameBytes long; another size throws std::invalid_argument.
  DecodedDepth decode(std::span<const uint8_t> raw_frame) const;

  // Pixels whose x/z tables did not converge in the undistortion; the
  // caller reports them (the Kinect v2 camera logs a warning).
  int unconvergedPixels() const { return unconverged_; }
  // The loops this decoder runs: Baseline or Avx2, never Auto.
  DecoderLoops loops() const { return loops_; }

 private:
  struct Scratch;
  // Runs the loops of loops_ (each stage built for baseline x86-64 and for AVX2).
  void decodeInto(std::span<const uint8_t> raw, Scratch& scratch, DecodedDepth& out) const;

  DecoderLoops loops_ = DecoderLoops::Baseline;
  DepthDecoderOptions options_;
  int unconverged_ = 0;
  std::vector<float> xtable_, ztable_;  // device column, output row; row-major
  // Six planes: for group k, gain * cos(theta_k) then gain * sin(theta_k)
  // (5.1), theta_k the P0 phase offset of the pixel.
  std::vector<float> trig_;
  std::vector<float> valid_;  // 1 where a pixel is decoded (not columns 0, 511; z table > 0)
  // Reused between frames; a concurrent decode() allocates its own.
  mutable std::mutex scratch_mutex_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace lenslet::kinect2

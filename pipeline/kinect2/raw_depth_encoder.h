#pragma once
// The Kinect v2 depth decoding model run backwards, for the simulated device:
// a depth map and an amplitude map become the ten raw sub-images that
// DepthDecoder turns back into that depth (docs/spec/kinect2-usb.md §4.4-5.6).
//
// Per pixel and frequency group: the phase the decoder expects at that depth
// (inverting 5.6, the unwrapping of 5.5 and the P0 offsets), the group's
// amplitude from the amplitude map, the three phase-step measurements, each
// companded to the nearest representable 11-bit code and packed in the
// stream layout, mirrored. Sub-image 9 carries the amplitude as a plain
// measurement (the decoder ignores it). A depth <= 0 gives a zero-amplitude
// (invalid) pixel.

#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/kinect2/device_params.h"

namespace lenslet::kinect2 {

// Holds the per-pixel tables (x/z tables, P0 phases) between frames.
class RawDepthEncoder {
 public:
  RawDepthEncoder(const DepthCameraParams& params, const P0Tables& p0);
  // As encodeRawDepth below.
  std::vector<uint8_t> encode(const cv::Mat& depth_mm, const cv::Mat& amplitude) const;

 private:
  std::vector<float> xtable_, ztable_;
  std::array<std::vector<double>, 3> theta_;  // P0 phase offset per group and pixel
};

// One frame without keeping the tables. depth_mm / amplitude: un-mirrored 424x512 CV_32FC1;
// amplitude is in the decoder's IR units (0..65535, as DecodedDepth::ir). Returns
// kRawDepthFrameBytes as the device sends them (footers left out).
std::vector<uint8_t> encodeRawDepth(const cv::Mat& depth_mm, const cv::Mat& amplitude,
                                    const DepthCameraParams& params, const P0Tables& p0);

// Smooth, plausible P0 tables (a few thousand units of slowly varying
// offset plus a little per-pixel noise), reproducible from the seed.
P0Tables syntheticP0Tables(uint64_t seed);
// The spec's typical values (2.5.5, 2.5.7).
DepthCameraParams typicalDepthCameraParams();
ColorCameraParams typicalColorCameraParams();

}  // namespace lenslet::kinect2

#pragma once
// The Kinect v2's calibration responses as bytes (docs/spec/kinect2-usb.md
// §2.5.5-2.5.7): depth intrinsics (92 bytes), the three P0 phase-offset tables
// (at least 1 302 572 bytes) and the colour/registration parameters (12 981
// bytes, packed: floats at odd offsets). Little-endian. Encoding writes the
// fields we know and zeros elsewhere, so encode -> parse gives back exactly
// what was encoded.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet::kinect2 {

// Intrinsics of the 512x424 depth/IR image in the device's own (mirrored)
// orientation; Brown-Conrady, OpenCV's convention.
struct DepthCameraParams {
  float fx, fy, cx, cy, k1, k2, p1, p2, k3;
};

// Registration model of docs/spec/kinect2-usb.md §6 (polynomial in depth-pixel coordinates).
// mx/my in the response's order: x^3, y^3, x^2y, xy^2, x^2, y^2, xy, x, y, 1.
struct ColorCameraParams {
  float color_f, color_cx, color_cy, shift_d, shift_m;
  std::array<float, 10> mx, my;
};

// Each table 512*424 values, row-major, rows as in the response (not flipped).
struct P0Tables {
  std::array<std::vector<uint16_t>, 3> table;
};

inline constexpr std::size_t kDepthCameraParamsBytes = 92;
inline constexpr std::size_t kColorCameraParamsBytes = 12981;
inline constexpr std::size_t kP0TablesMinBytes = 1302572;  // header + three tables + separators

Result<DepthCameraParams> parseDepthCameraParams(std::span<const uint8_t> bytes);
std::vector<uint8_t> encodeDepthCameraParams(const DepthCameraParams& params);

Result<ColorCameraParams> parseColorCameraParams(std::span<const uint8_t> bytes);
std::vector<uint8_t> encodeColorCameraParams(const ColorCameraParams& params);

// Accepts trailing data after the third table (its length is unknown).
Result<P0Tables> parseP0Tables(std::span<const uint8_t> bytes);
// Throws std::invalid_argument if a table does not hold 512*424 values.
std::vector<uint8_t> encodeP0Tables(const P0Tables& tables);

}  // namespace lenslet::kinect2

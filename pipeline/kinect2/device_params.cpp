#include "pipeline/kinect2/device_params.h"

#include <bit>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "pipeline/kinect2/byte_io.h"
#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {
namespace {

using namespace byte_io;

// The P0 tables are copied in bulk: the host is little-endian like the
// device (Debian on x86-64 / arm64).
static_assert(std::endian::native == std::endian::little);

constexpr std::size_t kTableValues = std::size_t{kDepthWidth} * kDepthHeight;
// 2.5.6: eight u32 and one u16 of header, then each table followed by two
// u16 separators (the second belongs to the next table's lead-in).
constexpr std::size_t kP0TableOffsets[3] = {34, 434214, 868394};

Error sizeError(const char* response, std::size_t expected, std::size_t got, bool at_least) {
  return Error::device(fmt::format("Kinect v2 {} response: expected {}{} bytes, got {}", response,
                                   at_least ? "at least " : "", expected, got));
}

}  // namespace

Result<DepthCameraParams> parseDepthCameraParams(std::span<const uint8_t> bytes) {
  if (bytes.size() != kDepthCameraParamsBytes) {
    return sizeError("depth camera parameters (0x22/3)", kDepthCameraParamsBytes, bytes.size(),
                     false);
  }
  DepthCameraParams p{};
  p.fx = readF32(bytes, 0);
  p.fy = readF32(bytes, 4);
  p.cx = readF32(bytes, 12);
  p.cy = readF32(bytes, 16);
  p.k1 = readF32(bytes, 20);
  p.k2 = readF32(bytes, 24);
  p.p1 = readF32(bytes, 28);
  p.p2 = readF32(bytes, 32);
  p.k3 = readF32(bytes, 36);
  return p;
}

std::vector<uint8_t> encodeDepthCameraParams(const DepthCameraParams& p) {
  std::vector<uint8_t> bytes(kDepthCameraParamsBytes, 0);
  writeF32(bytes, 0, p.fx);
  writeF32(bytes, 4, p.fy);
  writeF32(bytes, 12, p.cx);
  writeF32(bytes, 16, p.cy);
  writeF32(bytes, 20, p.k1);
  writeF32(bytes, 24, p.k2);
  writeF32(bytes, 28, p.p1);
  writeF32(bytes, 32, p.p2);
  writeF32(bytes, 36, p.k3);
  return bytes;
}

Result<ColorCameraParams> parseColorCameraParams(std::span<const uint8_t> bytes) {
  if (bytes.size() != kColorCameraParamsBytes) {
    return sizeError("colour camera parameters (0x22/4)", kColorCameraParamsBytes, bytes.size(),
                     false);
  }
  ColorCameraParams p{};
  p.color_f = readF32(bytes, 1);
  p.color_cx = readF32(bytes, 5);
  p.color_cy = readF32(bytes, 9);
  p.shift_d = readF32(bytes, 13);
  p.shift_m = readF32(bytes, 17);
  for (std::size_t i = 0; i < 10; ++i) {
    p.mx[i] = readF32(bytes, 21 + 4 * i);
    p.my[i] = readF32(bytes, 61 + 4 * i);
  }
  return p;
}

std::vector<uint8_t> encodeColorCameraParams(const ColorCameraParams& p) {
  std::vector<uint8_t> bytes(kColorCameraParamsBytes, 0);
  bytes[0] = 1;  // table_id as seen on devices
  writeF32(bytes, 1, p.color_f);
  writeF32(bytes, 5, p.color_cx);
  writeF32(bytes, 9, p.color_cy);
  writeF32(bytes, 13, p.shift_d);
  writeF32(bytes, 17, p.shift_m);
  for (std::size_t i = 0; i < 10; ++i) {
    writeF32(bytes, 21 + 4 * i, p.mx[i]);
    writeF32(bytes, 61 + 4 * i, p.my[i]);
  }
  return bytes;
}

Result<P0Tables> parseP0Tables(std::span<const uint8_t> bytes) {
  if (bytes.size() < kP0TablesMinBytes) {
    return sizeError("P0 tables (0x22/2)", kP0TablesMinBytes, bytes.size(), true);
  }
  P0Tables tables;
  for (std::size_t k = 0; k < 3; ++k) {
    tables.table[k].resize(kTableValues);
    std::memcpy(tables.table[k].data(), bytes.data() + kP0TableOffsets[k],
                kTableValues * sizeof(uint16_t));
  }
  return tables;
}

std::vector<uint8_t> encodeP0Tables(const P0Tables& tables) {
  std::vector<uint8_t> bytes(kP0TablesMinBytes, 0);
  for (std::size_t k = 0; k < 3; ++k) {
    if (tables.table[k].size() != kTableValues) {
      throw std::invalid_argument(fmt::format("encodeP0Tables: table {} holds {} values, not {}", k,
                                              tables.table[k].size(), kTableValues));
    }
    std::memcpy(bytes.data() + kP0TableOffsets[k], tables.table[k].data(),
                kTableValues * sizeof(uint16_t));
  }
  return bytes;
}

}  // namespace lenslet::kinect2

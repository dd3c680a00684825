#include "pipeline/kinect2/device_params.h"

#include <bit>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {
namespace {

constexpr std::size_t kTableValues = std::size_t{kDepthWidth} * kDepthHeight;
// 2.5.6: eight u32 and one u16 of header, then each table followed by two
// u16 separators (the second belongs to the next table's lead-in).
constexpr std::size_t kP0TableOffsets[3] = {34, 434214, 868394};

// The host is little-endian like the device (Debian on x86-64 / arm64), so a
// memcpy is the conversion; it also handles the odd offsets of 2.5.7.
static_assert(std::endian::native == std::endian::little);

template <typename T>
T readAt(std::span<const uint8_t> bytes, std::size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

template <typename T>
void writeAt(std::vector<uint8_t>& bytes, std::size_t offset, T value) {
  std::memcpy(bytes.data() + offset, &value, sizeof(T));
}

Error sizeError(const char* response, std::size_t expected, std::size_t got, bool at_least) {
  return Error{fmt::format("Kinect v2 {} response: expected {}{} bytes, got {}", response,
                           at_least ? "at least " : "", expected, got)};
}

}  // namespace

Result<DepthCameraParams> parseDepthCameraParams(std::span<const uint8_t> bytes) {
  if (bytes.size() != kDepthCameraParamsBytes) {
    return sizeError("depth camera parameters (0x22/3)", kDepthCameraParamsBytes, bytes.size(),
                     false);
  }
  DepthCameraParams p{};
  p.fx = readAt<float>(bytes, 0);
  p.fy = readAt<float>(bytes, 4);
  p.cx = readAt<float>(bytes, 12);
  p.cy = readAt<float>(bytes, 16);
  p.k1 = readAt<float>(bytes, 20);
  p.k2 = readAt<float>(bytes, 24);
  p.p1 = readAt<float>(bytes, 28);
  p.p2 = readAt<float>(bytes, 32);
  p.k3 = readAt<float>(bytes, 36);
  return p;
}

std::vector<uint8_t> encodeDepthCameraParams(const DepthCameraParams& p) {
  std::vector<uint8_t> bytes(kDepthCameraParamsBytes, 0);
  writeAt(bytes, 0, p.fx);
  writeAt(bytes, 4, p.fy);
  writeAt(bytes, 12, p.cx);
  writeAt(bytes, 16, p.cy);
  writeAt(bytes, 20, p.k1);
  writeAt(bytes, 24, p.k2);
  writeAt(bytes, 28, p.p1);
  writeAt(bytes, 32, p.p2);
  writeAt(bytes, 36, p.k3);
  return bytes;
}

Result<ColorCameraParams> parseColorCameraParams(std::span<const uint8_t> bytes) {
  if (bytes.size() != kColorCameraParamsBytes) {
    return sizeError("colour camera parameters (0x22/4)", kColorCameraParamsBytes, bytes.size(),
                     false);
  }
  ColorCameraParams p{};
  p.color_f = readAt<float>(bytes, 1);
  p.color_cx = readAt<float>(bytes, 5);
  p.color_cy = readAt<float>(bytes, 9);
  p.shift_d = readAt<float>(bytes, 13);
  p.shift_m = readAt<float>(bytes, 17);
  for (std::size_t i = 0; i < 10; ++i) {
    p.mx[i] = readAt<float>(bytes, 21 + 4 * i);
    p.my[i] = readAt<float>(bytes, 61 + 4 * i);
  }
  return p;
}

std::vector<uint8_t> encodeColorCameraParams(const ColorCameraParams& p) {
  std::vector<uint8_t> bytes(kColorCameraParamsBytes, 0);
  bytes[0] = 1;  // table_id as seen on devices
  writeAt(bytes, 1, p.color_f);
  writeAt(bytes, 5, p.color_cx);
  writeAt(bytes, 9, p.color_cy);
  writeAt(bytes, 13, p.shift_d);
  writeAt(bytes, 17, p.shift_m);
  for (std::size_t i = 0; i < 10; ++i) {
    writeAt(bytes, 21 + 4 * i, p.mx[i]);
    writeAt(bytes, 61 + 4 * i, p.my[i]);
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

#pragma once
// Little-endian reads and writes at any offset (the Kinect v2's layouts are
// little-endian and often unaligned), for the parameter responses here and
// the driver's protocol and stream parsers (hal/kinect2/).

#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

namespace lenslet::kinect2::byte_io {

inline uint32_t readU32(std::span<const uint8_t> bytes, size_t offset) {
  return static_cast<uint32_t>(bytes[offset]) | static_cast<uint32_t>(bytes[offset + 1]) << 8 |
         static_cast<uint32_t>(bytes[offset + 2]) << 16 |
         static_cast<uint32_t>(bytes[offset + 3]) << 24;
}

inline uint16_t readU16(std::span<const uint8_t> bytes, size_t offset) {
  return static_cast<uint16_t>(bytes[offset] | bytes[offset + 1] << 8);
}

inline float readF32(std::span<const uint8_t> bytes, size_t offset) {
  const uint32_t bits = readU32(bytes, offset);
  float value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

inline void writeU32(std::span<uint8_t> bytes, size_t offset, uint32_t value) {
  for (int i = 0; i < 4; ++i) {
    bytes[offset + static_cast<size_t>(i)] = static_cast<uint8_t>(value >> (8 * i));
  }
}

inline void writeF32(std::span<uint8_t> bytes, size_t offset, float value) {
  uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  writeU32(bytes, offset, bits);
}

inline void appendU32(std::vector<uint8_t>& bytes, uint32_t value) {
  for (int i = 0; i < 4; ++i) {
    bytes.push_back(static_cast<uint8_t>(value >> (8 * i)));
  }
}

}  // namespace lenslet::kinect2::byte_io

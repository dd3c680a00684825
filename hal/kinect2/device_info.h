#pragma once
// The small responses of the Kinect v2 (docs/spec/kinect2-usb.md §2.5.1, 2.5.2, 2.5.4): serial
// number, firmware versions and status. Parsing for the driver, encoding for
// the simulated device.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet::hal::kinect2 {

constexpr size_t kSerialResponseBytes = 0x80;
constexpr size_t kFirmwareResponseBytes = 0x200;
constexpr size_t kFirmwareRecordBytes = 16;
constexpr size_t kMainFirmwareRecord = 3;  // the "main blob" reported as the firmware version

struct FirmwareVersion {
  uint16_t major = 0;
  uint16_t minor = 0;
  uint32_t revision = 0;
  uint32_t build = 0;

  std::string toString() const;  // "4.0.3912.0"
  bool operator==(const FirmwareVersion&) const = default;
};

// UTF-16LE text ending in NUL; the low byte of each unit is kept.
Result<std::string> parseSerial(std::span<const uint8_t> response);
std::vector<uint8_t> encodeSerial(const std::string& serial);

// All 16-byte records of the 512-byte table.
Result<std::vector<FirmwareVersion>> parseFirmwareVersions(std::span<const uint8_t> response);
std::vector<uint8_t> encodeFirmwareVersions(const std::vector<FirmwareVersion>& records);
// Record 3 as text; an Error if the table is shorter.
Result<std::string> mainFirmwareVersion(const std::vector<FirmwareVersion>& records);

Result<uint32_t> parseStatus(std::span<const uint8_t> response);
inline bool statusReady(uint32_t status) {
  return (status & 1u) != 0;
}

}  // namespace lenslet::hal::kinect2

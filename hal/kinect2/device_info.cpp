#include "hal/kinect2/device_info.h"

#include "pipeline/kinect2/byte_io.h"

namespace lenslet::hal::kinect2 {

using namespace lenslet::kinect2::byte_io;

std::string FirmwareVersion::toString() const {
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(revision) +
         "." + std::to_string(build);
}

Result<std::string> parseSerial(std::span<const uint8_t> response) {
  if (response.size() < kSerialResponseBytes) {
    return Error::device("serial number response: expected " +
                         std::to_string(kSerialResponseBytes) + " bytes, got " +
                         std::to_string(response.size()));
  }
  std::string serial;
  for (size_t i = 0; i + 1 < kSerialResponseBytes; i += 2) {
    const uint16_t unit = readU16(response, i);
    if (unit == 0) {
      return serial;
    }
    serial.push_back(static_cast<char>(unit & 0xFF));
  }
  return Error::device("serial number response: no terminating NUL in " +
                       std::to_string(kSerialResponseBytes) + " bytes");
}

std::vector<uint8_t> encodeSerial(const std::string& serial) {
  std::vector<uint8_t> bytes(kSerialResponseBytes, 0);
  for (size_t i = 0; i < serial.size() && 2 * i + 2 < kSerialResponseBytes; ++i) {
    bytes[2 * i] = static_cast<uint8_t>(serial[i]);
  }
  return bytes;
}

Result<std::vector<FirmwareVersion>> parseFirmwareVersions(std::span<const uint8_t> response) {
  if (response.size() < kFirmwareResponseBytes) {
    return Error::device("firmware versions response: expected " +
                         std::to_string(kFirmwareResponseBytes) + " bytes, got " +
                         std::to_string(response.size()));
  }
  std::vector<FirmwareVersion> records;
  for (size_t offset = 0; offset + kFirmwareRecordBytes <= kFirmwareResponseBytes;
       offset += kFirmwareRecordBytes) {
    const uint32_t maj_min = readU32(response, offset);
    records.push_back(FirmwareVersion{
        static_cast<uint16_t>(maj_min >> 16), static_cast<uint16_t>(maj_min & 0xFFFF),
        readU32(response, offset + 4), readU32(response, offset + 8)});
  }
  return records;
}

std::vector<uint8_t> encodeFirmwareVersions(const std::vector<FirmwareVersion>& records) {
  std::vector<uint8_t> bytes(kFirmwareResponseBytes, 0);
  for (size_t i = 0; i < records.size() && (i + 1) * kFirmwareRecordBytes <= bytes.size(); ++i) {
    const size_t offset = i * kFirmwareRecordBytes;
    writeU32(bytes, offset, static_cast<uint32_t>(records[i].major) << 16 | records[i].minor);
    writeU32(bytes, offset + 4, records[i].revision);
    writeU32(bytes, offset + 8, records[i].build);
  }
  return bytes;
}

Result<std::string> mainFirmwareVersion(const std::vector<FirmwareVersion>& records) {
  if (records.size() <= kMainFirmwareRecord) {
    return Error::device("firmware versions response: no record " +
                         std::to_string(kMainFirmwareRecord));
  }
  return records[kMainFirmwareRecord].toString();
}

Result<uint32_t> parseStatus(std::span<const uint8_t> response) {
  if (response.size() < 4) {
    return Error::device("status response: expected 4 bytes, got " +
                         std::to_string(response.size()));
  }
  return readU32(response, 0);
}

}  // namespace lenslet::hal::kinect2

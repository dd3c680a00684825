// The Kinect v2's small responses and parameter pages from arbitrary bytes:
// serial, firmware table, status, a command request, a completion record,
// the depth and colour parameters and the P0 tables. The first byte picks
// the parser; with its high bit set the rest is cut or zero-padded to the
// size the parser expects, so that the fuzzer need not find it.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "hal/kinect2/command_protocol.h"
#include "hal/kinect2/device_info.h"
#include "pipeline/kinect2/device_params.h"

namespace k2 = lenslet::hal::kinect2;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) {
    return 0;
  }
  const uint8_t pick = data[0];
  std::vector<uint8_t> bytes(data + 1, data + size);
  const size_t expected[] = {k2::kSerialResponseBytes,
                             k2::kFirmwareResponseBytes,
                             4,
                             k2::kRequestHeaderBytes + 16,
                             k2::kCompletionBytes,
                             lenslet::kinect2::kDepthCameraParamsBytes,
                             lenslet::kinect2::kColorCameraParamsBytes,
                             lenslet::kinect2::kP0TablesMinBytes};
  const size_t which = (pick & 0x7F) % (sizeof expected / sizeof expected[0]);
  if ((pick & 0x80) != 0) {
    bytes.resize(expected[which], 0);
  }
  const std::span<const uint8_t> in(bytes);
  switch (which) {
    case 0:
      (void)k2::parseSerial(in).ok();
      break;
    case 1:
      if (auto records = k2::parseFirmwareVersions(in); records) {
        (void)k2::mainFirmwareVersion(*records).ok();
      }
      break;
    case 2:
      (void)k2::parseStatus(in).ok();
      break;
    case 3:
      (void)k2::parseRequest(in).ok();
      break;
    case 4:
      (void)k2::isCompletion(in);
      break;
    case 5:
      (void)lenslet::kinect2::parseDepthCameraParams(in).ok();
      break;
    case 6:
      (void)lenslet::kinect2::parseColorCameraParams(in).ok();
      break;
    default:
      (void)lenslet::kinect2::parseP0Tables(in).ok();
      break;
  }
  return 0;
}

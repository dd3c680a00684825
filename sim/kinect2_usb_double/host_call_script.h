#pragma once
// What the Kinect v2 USB double expects of the host: the order of its calls
// (bring-up, start, stop, close and the firmware probe of docs/spec/kinect2-usb.md
// §1.5-1.7) and the fields of each command (docs/spec/kinect2-usb.md §2.4).
// The double records every mismatch as a protocol violation and carries on
// as the device would.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lenslet::sim::kinect2_usb_double {

// The expected sequence of host operations, one token each: "claim <i>",
// "release <i>", "alt <i> <a>", "control <type> <req> <value> <index>"
// (hex), "cmd <id hex> <params decimal...>", "get_configuration",
// "iso_bpi <i> <a> <ep hex>".
class HostCallScript {
 public:
  // A fresh session (open()): the script starts at the bring-up.
  void restart();
  // One host operation. Returns the violation when it is not the one expected.
  std::optional<std::string> check(const std::string& op);

 private:
  int phase_ = 0;
  int previous_phase_ = 0;
  size_t index_ = 0;
};

// max_response_length the host must ask for, by command id (and data page);
// nothing for a command the device does not know.
std::optional<uint32_t> expectedMaxResponse(uint32_t id, const std::vector<uint32_t>& params);
// How many parameters a command carries.
size_t expectedParams(uint32_t id);

}  // namespace lenslet::sim::kinect2_usb_double

#include "hal/kinect2/usb_transport.h"

#include <cstdio>
#include <string_view>

namespace lenslet::hal::kinect2 {

const char* toString(TransferStatus status) {
  switch (status) {
    case TransferStatus::Completed:
      return "completed";
    case TransferStatus::Error:
      return "transfer error";
    case TransferStatus::TimedOut:
      return "timeout";
    case TransferStatus::Cancelled:
      return "cancelled";
    case TransferStatus::NoDevice:
      return "device gone";
    case TransferStatus::Overflow:
      return "overflow";
  }
  return "unknown";
}

Error transferError(const std::string& device, const std::string& call, TransferStatus status) {
  return Error::device(device + ": " + call + ": " + toString(status));
}

namespace {
bool endsWith(const std::string& text, std::string_view suffix) {
  return text.size() >= suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(),
                                                      suffix.data(), suffix.size()) == 0;
}
}  // namespace

bool isTimeout(const Error& error) {
  return endsWith(error.message, toString(TransferStatus::TimedOut));
}

bool isNoDevice(const Error& error) {
  return endsWith(error.message, toString(TransferStatus::NoDevice));
}

std::string deviceName(const UsbDeviceInfo& info) {
  char ids[16];
  std::snprintf(ids, sizeof ids, "%04x:%04x", info.vendor_id, info.product_id);
  if (!info.serial.empty()) {
    return std::string(ids) + " serial " + info.serial;
  }
  return std::string(ids) + " at bus " + std::to_string(info.bus) + " dev " +
         std::to_string(info.address);
}

}  // namespace lenslet::hal::kinect2

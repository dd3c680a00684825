#pragma once
// The USB boundary of the Kinect v2 driver. Everything above it (command
// protocol, bring-up, stream parsers, the camera) talks to a UsbTransport and
// the UsbDevice it opens, so that the same code runs against libusb
// (libusb_transport.h) and against the simulated device
// (sim/kinect2_usb_double/kinect2_usb_double.h).
//
// Errors are values that name the device and the call and end with the
// TransferStatus text of the failure, e.g.
//   "045e:02c4 serial 0123: bulk OUT 0x02: timeout"
// so that callers tell timeouts and unplugs apart (isTimeout, isNoDevice).
//
// Threads. Synchronous calls (control, bulk, interfaces) run on the caller's
// thread. Stream pools deliver completed transfers to their callback on the
// transport's event thread, one at a time, in completion order; a callback
// must not block (copy what it needs and return) and must not call
// stopStreams(). After the callback returns the transfer is resubmitted,
// unless the pool is being stopped or the device is gone.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet::hal::kinect2 {

constexpr uint16_t kMicrosoftVendorId = 0x045E;
constexpr uint16_t kKinect2ProductId = 0x02D8;
constexpr uint16_t kKinect2PreviewProductId = 0x02C4;

// Interfaces and endpoints (docs/spec/kinect2-usb.md §1.2, 1.3).
constexpr int kControlInterface = 0;
constexpr int kDepthInterface = 1;
constexpr uint8_t kCommandOutEndpoint = 0x02;
constexpr uint8_t kCommandInEndpoint = 0x81;
constexpr uint8_t kColorEndpoint = 0x83;
constexpr uint8_t kDepthEndpoint = 0x84;

// A device seen by enumeration, not opened.
struct UsbDeviceInfo {
  uint16_t vendor_id = 0;
  uint16_t product_id = 0;
  int bus = 0;
  int address = 0;
  std::string serial;   // iSerialNumber; empty if it could not be read
  std::string problem;  // set when the device is seen but cannot be opened (permissions, busy)
};

// The 8-byte setup of a control transfer without a data stage in (all the
// Kinect's requests are host-to-device).
struct ControlRequest {
  uint8_t request_type = 0;
  uint8_t request = 0;
  uint16_t value = 0;
  uint16_t index = 0;
};

enum class TransferStatus {
  Completed,  // data (possibly short) arrived
  Error,      // transfer or packet failed (CRC, babble, ...)
  TimedOut,
  Cancelled,  // stopStreams()
  NoDevice,   // the device went away
  Overflow,   // the device sent more than the buffer holds
};

const char* toString(TransferStatus status);

struct IsoPacketResult {
  uint32_t actual_length = 0;
  TransferStatus status = TransferStatus::Completed;
};

// One completed transfer of a stream pool. For bulk, `data` is the bytes
// received. For isochronous, `data` is the whole transfer buffer and packet i
// starts at i * packet_stride whatever the actual lengths of earlier packets
// (docs/spec/kinect2-usb.md §4.1).
struct CompletedTransfer {
  uint8_t endpoint = 0;
  TransferStatus status = TransferStatus::Completed;
  std::span<const uint8_t> data;
  size_t packet_stride = 0;
  std::span<const IsoPacketResult> packets;  // empty for bulk
};

using TransferCallback = std::function<void(const CompletedTransfer&)>;

struct StreamPoolConfig {
  uint8_t endpoint = 0;
  bool isochronous = false;
  int transfers = 0;              // transfers kept in flight
  int packets_per_transfer = 0;   // isochronous only (<= 128, the usbfs limit)
  size_t bytes_per_packet = 0;    // isochronous: the packet stride
  size_t bytes_per_transfer = 0;  // bulk only
  unsigned timeout_ms = 1000;
};

// An opened device. Destroying it stops its streams, releases what it
// claimed and closes it.
class UsbDevice {
 public:
  virtual ~UsbDevice() = default;

  // "045e:02c4 serial 0123", the prefix of every message about this device.
  virtual const std::string& name() const = 0;
  virtual const UsbDeviceInfo& info() const = 0;

  virtual Result<int> configuration() = 0;
  virtual Status setConfiguration(int value) = 0;
  virtual Status claimInterface(int interface) = 0;
  virtual Status releaseInterface(int interface) = 0;
  virtual Status setAltSetting(int interface, int alt) = 0;

  // Host-to-device control transfer with an optional data stage.
  virtual Status control(const ControlRequest& request, std::span<const uint8_t> data,
                         unsigned timeout_ms) = 0;

  // Synchronous bulk transfers; the number of bytes moved.
  virtual Result<size_t> bulkWrite(uint8_t endpoint, std::span<const uint8_t> data,
                                   unsigned timeout_ms) = 0;
  virtual Result<size_t> bulkRead(uint8_t endpoint, std::span<uint8_t> buffer,
                                  unsigned timeout_ms) = 0;

  // wBytesPerInterval of an isochronous endpoint from its SuperSpeed
  // companion descriptor in configuration 1 (docs/spec/kinect2-usb.md §1.3).
  virtual Result<uint32_t> isoBytesPerInterval(int interface, int alt, uint8_t endpoint) = 0;

  // Allocates and submits a pool; completed transfers go to `callback` on
  // the event thread until stopStreams().
  virtual Status startStream(const StreamPoolConfig& config, TransferCallback callback) = 0;

  // Cancels every pool and returns when no callback runs or can still run.
  // Runs on: any thread but the event thread.
  virtual void stopStreams() = 0;

  // Called once, on the event thread, when the device goes away (hotplug
  // departure or a transfer ending with NoDevice).
  virtual void setDisconnectHandler(std::function<void(const std::string& reason)> handler) = 0;
};

class UsbTransport {
 public:
  virtual ~UsbTransport() = default;

  // Kinect v2s attached now (both product ids), the internal hub excluded.
  virtual std::vector<UsbDeviceInfo> enumerate() = 0;

  // Opens the Kinect v2 with this serial ("" = the first found), retrying
  // a busy open and handling a reset that re-enumerates (docs/spec/kinect2-usb.md §1.5 steps 1-3).
  virtual Result<std::unique_ptr<UsbDevice>> open(const std::string& serial) = 0;
};

// The message of a failed call: "<device>: <call>: <toString(status)>".
Error transferError(const std::string& device, const std::string& call, TransferStatus status);
bool isTimeout(const Error& error);
bool isNoDevice(const Error& error);

// "045e:02c4 serial 0123" (or "045e:02c4 at bus 2 dev 5" without a serial).
std::string deviceName(const UsbDeviceInfo& info);

}  // namespace lenslet::hal::kinect2

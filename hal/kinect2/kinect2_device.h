#pragma once
// Bring-up, start, stop and close of one Kinect v2 over a UsbDevice, in the
// order of docs/spec/kinect2-usb.md §1.5-1.7. Owns the command channel.
//
// Threads: all calls on one thread (the camera's supervisor); stream
// callbacks run on the transport's event thread.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hal/kinect2/command_protocol.h"
#include "hal/kinect2/device_info.h"
#include "hal/kinect2/usb_transport.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::kinect2 {

constexpr uint32_t kMinIsoBytesPerInterval = 33792;
constexpr uint16_t kIsochDelayNs = 40;
// LED 1, constant, level 100 (docs/spec/kinect2-usb.md §2.5.9).
constexpr uint32_t kLedOn = 0x00640064;

// Standard requests of docs/spec/kinect2-usb.md §1.4.
namespace usb_request {
constexpr uint8_t kToDevice = 0x00;
constexpr uint8_t kToInterface = 0x01;
constexpr uint8_t kSetFeature = 0x03;
constexpr uint8_t kSetSel = 0x30;
constexpr uint8_t kSetIsochDelay = 0x31;
constexpr uint16_t kU1Enable = 48;
constexpr uint16_t kU2Enable = 49;
constexpr uint16_t kFunctionSuspend = 0;
constexpr uint16_t kSuspendVideo = 0x0300;  // low-power suspend + remote wake, interface 0
constexpr uint16_t kResumeVideo = 0x0000;
}  // namespace usb_request

struct Kinect2DeviceOptions {
  int status_polls = 50;          // docs/spec/kinect2-usb.md §1.6 step 10
  unsigned status_poll_ms = 100;  // between polls
  int command_attempts = 3;
  unsigned timeout_ms = 1000;
  // Pools (docs/spec/kinect2-usb.md §1.8, Linux defaults).
  int color_transfers = 20;
  size_t color_transfer_bytes = 16384;
  int depth_transfers = 60;
  int depth_packets_per_transfer = 8;
};

// What the start sequence read from the device. The parameter pages are
// kept raw; kinect2::parse* (pipeline/kinect2/device_params.h) reads them.
struct Kinect2DeviceData {
  std::string serial;    // from READ_DATA_PAGE 1
  std::string firmware;  // record 3, "4.0.3912.0"
  std::vector<FirmwareVersion> firmware_records;
  uint32_t status = 0;  // the last READ_STATUS
  bool ready = false;   // bit 0 seen within the polls
  std::vector<uint8_t> depth_params;
  std::vector<uint8_t> p0_tables;
  std::vector<uint8_t> color_params;
};

class Kinect2Device {
 public:
  // Spec 1.5 steps 4-11 on an opened device (the transport did 1-3).
  static Result<std::unique_ptr<Kinect2Device>> open(std::unique_ptr<UsbDevice> usb,
                                                     const Kinect2DeviceOptions& options = {});
  ~Kinect2Device();  // close()

  Kinect2Device(const Kinect2Device&) = delete;
  Kinect2Device& operator=(const Kinect2Device&) = delete;

  // Spec 1.6: reads the device's data, starts the streams and submits the
  // pools of the callbacks given (an empty callback: that pool is not
  // submitted).
  Result<Kinect2DeviceData> start(TransferCallback color, TransferCallback depth);

  // For a probe without streaming: resumes the video function, reads the
  // firmware table (record 3 as text), suspends the function again.
  Result<std::string> readFirmware();

  // Spec 1.7 stop (no-op if not streaming) and close. After the device has
  // gone (markGone), they only release what is held locally.
  void stop();
  void close();
  void markGone() { gone_ = true; }

  UsbDevice& usb() { return *usb_; }
  const std::string& name() const { return usb_->name(); }
  int commandRetries() const { return channel_.retries(); }

 private:
  Kinect2Device(std::unique_ptr<UsbDevice> usb, const Kinect2DeviceOptions& options);
  Status bringUp();
  Status control(uint8_t type, uint8_t request, uint16_t value, uint16_t index, const char* what);
  Result<std::vector<uint8_t>> run(const Command& command);

  std::unique_ptr<UsbDevice> usb_;
  Kinect2DeviceOptions options_;
  CommandChannel channel_;
  bool claimed_ = false;
  bool streaming_ = false;
  bool closed_ = false;
  bool gone_ = false;
};

}  // namespace lenslet::hal::kinect2

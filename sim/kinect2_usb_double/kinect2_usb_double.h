#pragma once
// A test double of the Kinect v2 at the USB boundary, for tests and
// benchmarks (not the simulated camera of sim/world): a UsbTransport with
// one device behind it that follows docs/spec/kinect2-usb.md byte for byte.
// The expected host calls live in host_call_script.h, the streams in
// stream_pump.h.
//
//  - Answers every command of docs/spec/kinect2-usb.md §2.4 with the documented layouts from
//    `Kinect2Content` (parameter pages, serial, firmware, status).
//  - Checks the host: the bring-up, start, stop and close order of docs/spec/kinect2-usb.md
//    §1.5-1.7 (a script of expected operations; the status poll may repeat;
//    a probe may read the firmware between open and start or close),
//    and every request's fields (magic, sequence counting from 0, the
//    max_response_length of docs/spec/kinect2-usb.md §2.4, reserved = 0). Anything else is
//    recorded as a protocol violation (violations()) and answered as the
//    device would.
//  - Streams, once the host has started streaming and submitted its pools,
//    colour frames (header, JPEG, padding, filler, footer) in 16 KiB bulk
//    transfers, and depth frames as isochronous packets of 8 x 33792 + 28312
//    bytes per sub-image with zero-length packets between sub-images, all
//    delivered on its own "event thread" at `frame_period_ms`.
//  - Faults: drop an iso packet, corrupt a colour footer, a short colour
//    transfer (of one frame), failed depth transfers (of one frame), unplug
//    mid-stream and replug, a command that times out once or always.
//
// Threads: the host's calls on any one thread; streams on the device's own
// thread; unplug()/replug()/faults from the test's thread.

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hal/kinect2/device_info.h"
#include "hal/kinect2/usb_transport.h"

namespace lenslet::sim::kinect2_usb_double {

struct Kinect2Content {
  std::string serial = "501185143042";
  std::vector<hal::kinect2::FirmwareVersion> firmware = {
      {1, 0, 3000, 0}, {2, 1, 3100, 0}, {3, 2, 3200, 0}, {4, 0, 3912, 0},
      {5, 0, 3912, 1}, {6, 3, 3912, 2}, {7, 4, 3912, 3}};
  std::vector<uint8_t> hardware_info = std::vector<uint8_t>(0x5C, 0);
  std::vector<uint8_t> depth_params;  // page 3, 92 bytes
  std::vector<uint8_t> p0_tables;     // page 2, >= 1 302 572 bytes
  std::vector<uint8_t> color_params;  // page 4, 12 981 bytes
  int status_polls_until_ready = 2;   // READ_STATUS reports bit 0 from this poll on
  uint32_t ready_status = 0x2603;
  uint32_t iso_bytes_per_interval = 33792;
  uint16_t product_id = hal::kinect2::kKinect2ProductId;
  int bus = 2;
  int address = 5;

  // Streams. Every frame sends the same content with its own sequence and
  // timestamp (266/267 ticks of 0.125 ms per frame at 30 Hz).
  std::vector<uint8_t> raw_depth;  // kRawFrameBytes: the 10 sub-images in order
  std::vector<uint8_t> jpeg;       // one colour JPEG
  double frame_period_ms = 33.333;
  int zero_packets_between = 2;  // zero-length iso packets after each sub-image
};

enum class Kinect2FaultKind {
  DropIsoPacket,         // frame `frame`, packet `packet` (0 .. 89) arrives failed
  CorruptColorFooter,    // frame `frame`'s colour footer magic is damaged
  ShortColorTransfer,    // frame `frame`'s first colour transfer loses its second half
  FailDepthTransfers,    // every depth transfer of frame `frame` completes with an error
  CommandTimeoutOnce,    // command `command_id` gets no answer once
  CommandTimeoutAlways,  // command `command_id` never gets an answer
};

struct Kinect2Fault {
  Kinect2FaultKind kind = Kinect2FaultKind::DropIsoPacket;
  uint32_t frame = 0;
  int packet = 0;
  uint32_t command_id = 0;
};

class Kinect2UsbDouble final : public hal::kinect2::UsbTransport {
 public:
  explicit Kinect2UsbDouble(Kinect2Content content);
  ~Kinect2UsbDouble() override;

  std::vector<hal::kinect2::UsbDeviceInfo> enumerate() override;
  Result<std::unique_ptr<hal::kinect2::UsbDevice>> open(const std::string& serial) override;

  // Runs on: any thread.
  void inject(const Kinect2Fault& fault);
  // The device goes away: calls fail with "device gone", each streaming pool
  // completes once with NoDevice, the disconnect handler runs.
  void unplug();
  // The device comes back fresh (a new session: script and sequence restart).
  void replug();

  // Called on the stream thread once frame `frame` (its depth footer's
  // sequence) has been handed to the host's pools in full: the moment it
  // arrived at the USB boundary, for a benchmark's latency. Runs on: any
  // thread; set it before streaming starts.
  void setFrameObserver(std::function<void(uint32_t frame)> observer);

  std::vector<std::string> violations() const;
  std::vector<std::string> operations() const;  // every host operation, in order
  uint32_t framesSent() const;                  // frames streamed so far
  int opens() const;
  bool streaming() const;

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace lenslet::sim::kinect2_usb_double

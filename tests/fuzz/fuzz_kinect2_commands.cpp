// The Kinect v2 bring-up and start sequence (hal/kinect2/kinect2_device.h)
// against a device whose every answer comes from the fuzzer: each bulk read
// on the command endpoint is, by one byte of the input, a timeout, an unplug,
// a completion record with any sequence, a data phase of any length, or what
// the protocol expects next; data phases start with the input's bytes. What start() returns is then
// parsed as the camera parses it. An exhausted input answers with timeouts, so every run ends.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hal/kinect2/command_protocol.h"
#include "hal/kinect2/kinect2_device.h"
#include "pipeline/kinect2/device_params.h"

#include "fuzz_input.h"

namespace {

namespace k2 = lenslet::hal::kinect2;
using lenslet::Error;
using lenslet::Ok;
using lenslet::Result;
using lenslet::Status;

class FuzzedDevice : public k2::UsbDevice {
 public:
  explicit FuzzedDevice(lenslet::fuzz::FuzzInput& input) : in_(input) {}

  const std::string& name() const override { return name_; }
  const k2::UsbDeviceInfo& info() const override { return info_; }
  Result<int> configuration() override {
    if (fails()) {
      return error("get configuration");
    }
    return 1;
  }
  Status setConfiguration(int) override { return status("set configuration"); }
  Status claimInterface(int) override { return status("claim interface"); }
  Status releaseInterface(int) override { return Ok{}; }
  Status setAltSetting(int, int) override { return status("set alt setting"); }
  Status control(const k2::ControlRequest&, std::span<const uint8_t>, unsigned) override {
    return status("control");
  }
  Result<size_t> bulkWrite(uint8_t, std::span<const uint8_t> data, unsigned) override {
    if (Result<k2::Request> request = k2::parseRequest(data); request) {
      sequence_ = request->sequence;
      data_due_ = request->max_response_bytes > 0;
    }
    switch (in_.u8() % 16) {
      case 0:
        return error("bulk OUT", k2::TransferStatus::TimedOut);
      case 1:
        return data.size() / 2;  // short
      default:
        return data.size();
    }
  }
  // Mostly what the protocol expects next (the data phase, then the
  // completion), so that the fuzzer gets through the start sequence; one
  // input byte in eight makes it something else.
  Result<size_t> bulkRead(uint8_t, std::span<uint8_t> buffer, unsigned) override {
    if (in_.empty()) {
      return error("bulk IN", k2::TransferStatus::TimedOut);
    }
    const uint8_t choice = in_.u8();
    const bool data_phase = data_due_;
    data_due_ = false;
    switch (choice % 16) {
      case 0:
        return error("bulk IN", k2::TransferStatus::TimedOut);
      case 1:
        return error("bulk IN", k2::TransferStatus::NoDevice);
      case 2:
        return completion(buffer, in_.u32());  // any sequence, perhaps early
      case 3:
        return dataPhase(buffer, std::min<size_t>(buffer.size(), in_.u32() % 0x200000));
      default:
        return data_phase ? dataPhase(buffer, buffer.size()) : completion(buffer, sequence_);
    }
  }
  Result<uint32_t> isoBytesPerInterval(int, int, uint8_t) override {
    if (fails()) {
      return error("iso bytes per interval");
    }
    return in_.u8() % 2 == 0 ? k2::kMinIsoBytesPerInterval : in_.u32();
  }
  Status startStream(const k2::StreamPoolConfig&, k2::TransferCallback) override {
    return status("start stream");
  }
  void stopStreams() override {}
  void setDisconnectHandler(std::function<void(const std::string&)>) override {}

 private:
  // One input byte: 1 in 32 calls fails.
  bool fails() { return in_.u8() % 32 == 31; }
  Error error(const char* call, k2::TransferStatus status = k2::TransferStatus::Error) const {
    return k2::transferError(name_, call, status);
  }
  Status status(const char* call) {
    if (fails()) {
      return error(call);
    }
    return Ok{};
  }

  size_t completion(std::span<uint8_t> buffer, uint32_t echoed) {
    const std::vector<uint8_t> record = k2::encodeCompletion(echoed, in_.u8() % 8 == 0 ? 1 : 0);
    const size_t n = std::min(buffer.size(), record.size());
    std::copy_n(record.begin(), n, buffer.begin());
    return n;
  }
  // n bytes: up to 255 from the input, then zeros, so that a long response
  // costs a short input.
  size_t dataPhase(std::span<uint8_t> buffer, size_t n) {
    const size_t from_input = std::min<size_t>(n, in_.u8());
    in_.fill(buffer.first(from_input));
    std::fill(buffer.begin() + static_cast<std::ptrdiff_t>(from_input),
              buffer.begin() + static_cast<std::ptrdiff_t>(n), uint8_t{0});
    return n;
  }

  lenslet::fuzz::FuzzInput& in_;
  std::string name_ = "fuzz";
  k2::UsbDeviceInfo info_{};
  uint32_t sequence_ = 0;
  bool data_due_ = false;  // the last request asked for a data phase
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  lenslet::fuzz::FuzzInput in(data, size);
  k2::Kinect2DeviceOptions options;
  options.status_polls = 3;
  options.status_poll_ms = 0;
  options.command_attempts = 2;
  options.timeout_ms = 0;
  Result<std::unique_ptr<k2::Kinect2Device>> device =
      k2::Kinect2Device::open(std::make_unique<FuzzedDevice>(in), options);
  if (!device) {
    return 0;
  }
  if (in.u8() % 4 == 0) {
    (void)(*device)->readFirmware().ok();
  }
  const k2::TransferCallback some = [](const k2::CompletedTransfer&) {};
  Result<k2::Kinect2DeviceData> started = (*device)->start(some, some);
  if (started) {
    (void)lenslet::kinect2::parseDepthCameraParams(started->depth_params).ok();
    (void)lenslet::kinect2::parseColorCameraParams(started->color_params).ok();
    (void)lenslet::kinect2::parseP0Tables(started->p0_tables).ok();
  }
  (*device)->stop();
  return 0;
}

#include "hal/kinect2/kinect2_device.h"

#include <chrono>
#include <thread>
#include <utility>

namespace lenslet::hal::kinect2 {

Kinect2Device::Kinect2Device(std::unique_ptr<UsbDevice> usb, const Kinect2DeviceOptions& options)
    : usb_(std::move(usb)),
      options_(options),
      channel_(*usb_, options.command_attempts, options.timeout_ms) {}

Kinect2Device::~Kinect2Device() {
  close();
}

Result<std::unique_ptr<Kinect2Device>> Kinect2Device::open(std::unique_ptr<UsbDevice> usb,
                                                           const Kinect2DeviceOptions& options) {
  std::unique_ptr<Kinect2Device> device(new Kinect2Device(std::move(usb), options));
  if (Status status = device->bringUp(); !status) {
    device->closed_ = true;  // nothing was started; release interfaces only
    if (device->claimed_) {
      (void)device->usb_->releaseInterface(kControlInterface);
      (void)device->usb_->releaseInterface(kDepthInterface);
    }
    return status.error();
  }
  return device;
}

Status Kinect2Device::control(uint8_t type, uint8_t request, uint16_t value, uint16_t index,
                              const char* what) {
  Status status =
      usb_->control(ControlRequest{type, request, value, index}, {}, options_.timeout_ms);
  if (!status) {
    return Error::device(std::string(what) + ": " + status.error().message);
  }
  return Ok{};
}

Status Kinect2Device::bringUp() {
  using namespace usb_request;
  Result<int> config = usb_->configuration();
  if (!config) {
    return config.error();
  }
  // Setting it without need fails with BUSY while snd-usb-audio holds 2/3.
  if (*config != 1) {
    if (Status s = usb_->setConfiguration(1); !s) {
      return s.error();
    }
  }
  if (Status s = usb_->claimInterface(kControlInterface); !s) {
    return s.error();
  }
  if (Status s = usb_->claimInterface(kDepthInterface); !s) {
    (void)usb_->releaseInterface(kControlInterface);
    return s.error();
  }
  claimed_ = true;
  if (Status s = control(kToDevice, kSetIsochDelay, kIsochDelayNs, 0, "SET_ISOCH_DELAY"); !s) {
    return s;
  }
  if (Status s = usb_->setAltSetting(kDepthInterface, 0); !s) {
    return s.error();
  }
  // U1_ENABLE fails with PIPE when the device enumerated at High-Speed.
  if (Status s = control(kToDevice, kSetFeature, kU1Enable, 0, "SET_FEATURE U1_ENABLE"); !s) {
    return Error::device(s.error().message + " (is the Kinect on a USB 3 port?)");
  }
  if (Status s = control(kToDevice, kSetFeature, kU2Enable, 0, "SET_FEATURE U2_ENABLE"); !s) {
    return s;
  }
  if (Status s =
          control(kToInterface, kSetFeature, kFunctionSuspend, kSuspendVideo, "FUNCTION_SUSPEND");
      !s) {
    return s;
  }
  Result<uint32_t> bpi = usb_->isoBytesPerInterval(kDepthInterface, 1, kDepthEndpoint);
  if (!bpi) {
    return bpi.error();
  }
  if (*bpi < kMinIsoBytesPerInterval) {
    return Error::device(name() + ": isochronous endpoint 0x84 reserves " + std::to_string(*bpi) +
                         " bytes per interval, need " + std::to_string(kMinIsoBytesPerInterval));
  }
  return Ok{};
}

Result<std::vector<uint8_t>> Kinect2Device::run(const Command& command) {
  return channel_.execute(command);
}

Result<Kinect2DeviceData> Kinect2Device::start(TransferCallback color, TransferCallback depth) {
  using namespace usb_request;
  Kinect2DeviceData data;
  if (Status s = control(kToInterface, kSetFeature, kFunctionSuspend, kResumeVideo,
                         "FUNCTION_SUSPEND (resume)");
      !s) {
    return s.error();
  }
  Result<std::vector<uint8_t>> firmware = run(readFirmwareVersionsCommand());
  if (!firmware) {
    return firmware.error();
  }
  Result<std::vector<FirmwareVersion>> records = parseFirmwareVersions(*firmware);
  if (!records) {
    return Error::device(name() + ": " + records.error().message);
  }
  Result<std::string> main = mainFirmwareVersion(*records);
  if (!main) {
    return Error::device(name() + ": " + main.error().message);
  }
  data.firmware_records = *records;
  data.firmware = *main;
  if (Result<std::vector<uint8_t>> r = run(readHardwareInfoCommand()); !r) {
    return r.error();
  }
  Result<std::vector<uint8_t>> serial = run(readDataPageCommand(data_page::kSerial));
  if (!serial) {
    return serial.error();
  }
  Result<std::string> text = parseSerial(*serial);
  if (!text) {
    return Error::device(name() + ": " + text.error().message);
  }
  data.serial = *text;
  for (const auto& [page, out] : {std::pair{data_page::kDepthParams, &data.depth_params},
                                  std::pair{data_page::kP0Tables, &data.p0_tables},
                                  std::pair{data_page::kColorParams, &data.color_params}}) {
    Result<std::vector<uint8_t>> r = run(readDataPageCommand(page));
    if (!r) {
      return r.error();
    }
    *out = std::move(r).value();
  }
  // LED 1 on, then LED 0 off ("SetMode" in libfreenect2).
  if (Result<std::vector<uint8_t>> r = run(setModeCommand(1, kLedOn, 0, 0)); !r) {
    return r.error();
  }
  if (Result<std::vector<uint8_t>> r = run(setModeCommand(0, 0, 0, 0)); !r) {
    return r.error();
  }
  for (int poll = 0; poll < options_.status_polls && !data.ready; ++poll) {
    if (poll > 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(options_.status_poll_ms));
    }
    Result<std::vector<uint8_t>> r = run(readStatusCommand());
    if (!r) {
      return r.error();
    }
    Result<uint32_t> status = parseStatus(*r);
    if (!status) {
      return Error::device(name() + ": " + status.error().message);
    }
    data.status = *status;
    data.ready = statusReady(*status);
  }
  // Not ready after the polls: libfreenect2 carries on, and so do we.
  if (Result<std::vector<uint8_t>> r = run(initStreamsCommand()); !r) {
    return r.error();
  }
  if (Status s = usb_->setAltSetting(kDepthInterface, 1); !s) {
    return Error::device(s.error().message +
                         " (not enough USB bandwidth? use a controller of its own)");
  }
  if (Result<std::vector<uint8_t>> r = run(readStatusCommand()); !r) {
    return r.error();
  } else if (Result<uint32_t> status = parseStatus(*r); status) {
    data.status = *status;
  }
  if (Result<std::vector<uint8_t>> r = run(setStreamingCommand(true)); !r) {
    return r.error();
  }
  streaming_ = true;
  if (color) {
    StreamPoolConfig pool;
    pool.endpoint = kColorEndpoint;
    pool.transfers = options_.color_transfers;
    pool.bytes_per_transfer = options_.color_transfer_bytes;
    pool.timeout_ms = options_.timeout_ms;
    if (Status s = usb_->startStream(pool, std::move(color)); !s) {
      return s.error();
    }
  }
  if (depth) {
    StreamPoolConfig pool;
    pool.endpoint = kDepthEndpoint;
    pool.isochronous = true;
    pool.transfers = options_.depth_transfers;
    pool.packets_per_transfer = options_.depth_packets_per_transfer;
    pool.bytes_per_packet = kMinIsoBytesPerInterval;
    pool.timeout_ms = options_.timeout_ms;
    if (Status s = usb_->startStream(pool, std::move(depth)); !s) {
      return s.error();
    }
  }
  return data;
}

Result<std::string> Kinect2Device::readFirmware() {
  using namespace usb_request;
  if (Status s = control(kToInterface, kSetFeature, kFunctionSuspend, kResumeVideo,
                         "FUNCTION_SUSPEND (resume)");
      !s) {
    return s.error();
  }
  Result<std::vector<uint8_t>> firmware = run(readFirmwareVersionsCommand());
  (void)control(kToInterface, kSetFeature, kFunctionSuspend, kSuspendVideo, "FUNCTION_SUSPEND");
  if (!firmware) {
    return firmware.error();
  }
  Result<std::vector<FirmwareVersion>> records = parseFirmwareVersions(*firmware);
  if (!records) {
    return Error::device(name() + ": " + records.error().message);
  }
  return mainFirmwareVersion(*records);
}

void Kinect2Device::stop() {
  if (!streaming_) {
    return;
  }
  streaming_ = false;
  usb_->stopStreams();
  if (gone_) {
    return;
  }
  using namespace usb_request;
  // Errors are ignored: stopping goes on as far as the device lets it.
  (void)usb_->setAltSetting(kDepthInterface, 0);
  (void)run(setModeCommand(1, kLedOn, 0, 0));
  (void)run(setModeCommand(0, 0, 0, 0));
  (void)run(stopCommand());
  (void)run(setStreamingCommand(false));
  for (int i = 0; i < 2; ++i) {
    (void)run(setModeCommand(1, 0, 0, 0));
    (void)run(setModeCommand(0, 0, 0, 0));
  }
  (void)control(kToInterface, kSetFeature, kFunctionSuspend, kSuspendVideo, "FUNCTION_SUSPEND");
}

void Kinect2Device::close() {
  if (closed_) {
    return;
  }
  stop();
  closed_ = true;
  usb_->stopStreams();
  if (!gone_) {
    (void)run(setModeCommand(1, kLedOn, 0, 0));
    (void)run(setModeCommand(0, 0, 0, 0));
  }
  // No SHUTDOWN (0x00): it reboots the device; libfreenect2 sends it on macOS only.
  if (claimed_) {
    (void)usb_->releaseInterface(kControlInterface);
    (void)usb_->releaseInterface(kDepthInterface);
    claimed_ = false;
  }
}

}  // namespace lenslet::hal::kinect2

#include "hal/kinect2/libusb_transport.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <utility>

#include <libusb.h>

namespace lenslet::hal::kinect2 {
namespace {

bool isKinect2(const libusb_device_descriptor& d) {
  return d.idVendor == kMicrosoftVendorId &&
         (d.idProduct == kKinect2ProductId || d.idProduct == kKinect2PreviewProductId);
}

TransferStatus statusOfError(int error) {
  switch (error) {
    case LIBUSB_ERROR_TIMEOUT:
      return TransferStatus::TimedOut;
    case LIBUSB_ERROR_NO_DEVICE:
      return TransferStatus::NoDevice;
    case LIBUSB_ERROR_OVERFLOW:
      return TransferStatus::Overflow;
    default:
      return TransferStatus::Error;
  }
}

TransferStatus statusOfTransfer(libusb_transfer_status status) {
  switch (status) {
    case LIBUSB_TRANSFER_COMPLETED:
      return TransferStatus::Completed;
    case LIBUSB_TRANSFER_TIMED_OUT:
      return TransferStatus::TimedOut;
    case LIBUSB_TRANSFER_CANCELLED:
      return TransferStatus::Cancelled;
    case LIBUSB_TRANSFER_NO_DEVICE:
      return TransferStatus::NoDevice;
    case LIBUSB_TRANSFER_OVERFLOW:
      return TransferStatus::Overflow;
    default:
      return TransferStatus::Error;
  }
}

// "<device>: <call>: <status>", with libusb's own name for other errors.
Error usbError(const std::string& device, const std::string& call, int error) {
  const TransferStatus status = statusOfError(error);
  if (status != TransferStatus::Error) {
    return transferError(device, call, status);
  }
  std::string hint;
  if (error == LIBUSB_ERROR_BUSY) {
    hint = " (another process holds the device)";
  } else if (error == LIBUSB_ERROR_ACCESS) {
    hint = " (install the udev rule for 045e:02d8/02c4)";
  } else if (error == LIBUSB_ERROR_PIPE) {
    hint = " (request stalled)";
  }
  return Error::device(device + ": " + call + ": " + libusb_error_name(error) + hint);
}

std::string hex2(unsigned value) {
  char text[8];
  std::snprintf(text, sizeof text, "%02x", value);
  return text;
}

UsbDeviceInfo describe(libusb_device* device, const libusb_device_descriptor& d) {
  UsbDeviceInfo info;
  info.vendor_id = d.idVendor;
  info.product_id = d.idProduct;
  info.bus = libusb_get_bus_number(device);
  info.address = libusb_get_device_address(device);
  return info;
}

std::string readSerial(libusb_device_handle* handle, const libusb_device_descriptor& d) {
  unsigned char text[256] = {};
  const int n = libusb_get_string_descriptor_ascii(handle, d.iSerialNumber, text, sizeof text);
  return n > 0 ? std::string(reinterpret_cast<char*>(text), static_cast<size_t>(n)) : "";
}

using DeviceList = std::unique_ptr<libusb_device*, void (*)(libusb_device**)>;

DeviceList deviceList(libusb_context* ctx, ssize_t& count) {
  libusb_device** list = nullptr;
  count = libusb_get_device_list(ctx, &list);
  return DeviceList(list, [](libusb_device** l) {
    if (l != nullptr) {
      libusb_free_device_list(l, 1);
    }
  });
}

class LibusbDevice;

}  // namespace

struct LibusbTransport::Impl {
  libusb_context* ctx = nullptr;
  std::thread event_thread;
  std::atomic<bool> stop{false};
  libusb_hotplug_callback_handle hotplug = 0;
  bool has_hotplug = false;
  std::mutex mutex;
  std::set<LibusbDevice*> open_devices;

  ~Impl() {
    stop = true;
    if (has_hotplug) {
      libusb_hotplug_deregister_callback(ctx, hotplug);
    }
    if (event_thread.joinable()) {
      event_thread.join();
    }
    libusb_exit(ctx);
  }
  void departed(libusb_device* device);
};

namespace {

// One pool of asynchronous transfers. Callbacks run on the event thread.
struct Pool {
  StreamPoolConfig config;
  TransferCallback callback;
  std::vector<libusb_transfer*> transfers;
  std::vector<std::vector<uint8_t>> buffers;
  std::vector<IsoPacketResult> packets;
  int in_flight = 0;
};

class LibusbDevice final : public UsbDevice {
 public:
  LibusbDevice(std::shared_ptr<LibusbTransport::Impl> transport, libusb_device_handle* handle,
               UsbDeviceInfo info)
      : transport_(std::move(transport)),
        handle_(handle),
        device_(libusb_get_device(handle)),
        info_(std::move(info)),
        name_(deviceName(info_)) {
    const std::lock_guard lock(transport_->mutex);
    transport_->open_devices.insert(this);
  }

  ~LibusbDevice() override {
    stopStreams();
    {
      const std::lock_guard lock(transport_->mutex);
      transport_->open_devices.erase(this);
    }
    libusb_close(handle_);
  }

  const std::string& name() const override { return name_; }
  const UsbDeviceInfo& info() const override { return info_; }
  libusb_device* device() const { return device_; }

  Result<int> configuration() override {
    int value = 0;
    if (const int r = libusb_get_configuration(handle_, &value); r != 0) {
      return usbError(name_, "get configuration", r);
    }
    return value;
  }
  Status setConfiguration(int value) override {
    return check(libusb_set_configuration(handle_, value),
                 "set configuration " + std::to_string(value));
  }
  Status claimInterface(int interface) override {
    return check(libusb_claim_interface(handle_, interface),
                 "claim interface " + std::to_string(interface));
  }
  Status releaseInterface(int interface) override {
    return check(libusb_release_interface(handle_, interface),
                 "release interface " + std::to_string(interface));
  }
  Status setAltSetting(int interface, int alt) override {
    return check(libusb_set_interface_alt_setting(handle_, interface, alt),
                 "interface " + std::to_string(interface) + " alt setting " + std::to_string(alt));
  }
  Status control(const ControlRequest& r, std::span<const uint8_t> data,
                 unsigned timeout_ms) override {
    const int n = libusb_control_transfer(handle_, r.request_type, r.request, r.value, r.index,
                                          const_cast<unsigned char*>(data.data()),
                                          static_cast<uint16_t>(data.size()), timeout_ms);
    const std::string call = "control request 0x" + hex2(r.request) + " value " +
                             std::to_string(r.value) + " index 0x" + hex2(r.index >> 8) +
                             hex2(r.index & 0xFF);
    return n < 0 ? Status(usbError(name_, call, n)) : Status(Ok{});
  }
  Result<size_t> bulkWrite(uint8_t endpoint, std::span<const uint8_t> data,
                           unsigned timeout_ms) override {
    int moved = 0;
    const int r = libusb_bulk_transfer(handle_, endpoint, const_cast<unsigned char*>(data.data()),
                                       static_cast<int>(data.size()), &moved, timeout_ms);
    if (r != 0) {
      return usbError(name_, "bulk OUT 0x" + hex2(endpoint), r);
    }
    return static_cast<size_t>(moved);
  }
  Result<size_t> bulkRead(uint8_t endpoint, std::span<uint8_t> buffer,
                          unsigned timeout_ms) override {
    int moved = 0;
    const int r = libusb_bulk_transfer(handle_, endpoint, buffer.data(),
                                       static_cast<int>(buffer.size()), &moved, timeout_ms);
    if (r != 0) {
      return usbError(name_, "bulk IN 0x" + hex2(endpoint), r);
    }
    return static_cast<size_t>(moved);
  }
  Result<uint32_t> isoBytesPerInterval(int interface, int alt, uint8_t endpoint) override {
    libusb_config_descriptor* config = nullptr;
    if (const int r = libusb_get_config_descriptor_by_value(device_, 1, &config); r != 0) {
      return usbError(name_, "configuration descriptor 1", r);
    }
    std::unique_ptr<libusb_config_descriptor, void (*)(libusb_config_descriptor*)> guard(
        config, libusb_free_config_descriptor);
    if (interface >= config->bNumInterfaces || alt >= config->interface[interface].num_altsetting) {
      return Error::device(name_ + ": no interface " + std::to_string(interface) + " alt " +
                           std::to_string(alt));
    }
    const libusb_interface_descriptor& desc = config->interface[interface].altsetting[alt];
    for (int e = 0; e < desc.bNumEndpoints; ++e) {
      if (desc.endpoint[e].bEndpointAddress != endpoint) {
        continue;
      }
      libusb_ss_endpoint_companion_descriptor* companion = nullptr;
      if (const int r = libusb_get_ss_endpoint_companion_descriptor(transport_->ctx,
                                                                    &desc.endpoint[e], &companion);
          r != 0) {
        return usbError(name_,
                        "SuperSpeed companion of endpoint 0x" + hex2(endpoint) +
                            " (is the Kinect on a USB 3 port?)",
                        r);
      }
      const uint32_t bytes = companion->wBytesPerInterval;
      libusb_free_ss_endpoint_companion_descriptor(companion);
      return bytes;
    }
    return Error::device(name_ + ": no endpoint 0x" + hex2(endpoint) + " at interface " +
                         std::to_string(interface) + " alt " + std::to_string(alt));
  }

  Status startStream(const StreamPoolConfig& config, TransferCallback callback) override {
    auto pool = std::make_unique<Pool>();
    pool->config = config;
    pool->callback = std::move(callback);
    const size_t bytes = config.isochronous ? static_cast<size_t>(config.packets_per_transfer) *
                                                  config.bytes_per_packet
                                            : config.bytes_per_transfer;
    pool->packets.resize(static_cast<size_t>(config.packets_per_transfer));
    for (int i = 0; i < config.transfers; ++i) {
      libusb_transfer* t =
          libusb_alloc_transfer(config.isochronous ? config.packets_per_transfer : 0);
      if (t == nullptr) {
        freePool(*pool);
        return Error::device(name_ + ": cannot allocate transfers for endpoint 0x" +
                             hex2(config.endpoint));
      }
      pool->buffers.emplace_back(bytes);
      pool->transfers.push_back(t);
      if (config.isochronous) {
        libusb_fill_iso_transfer(t, handle_, config.endpoint, pool->buffers.back().data(),
                                 static_cast<int>(bytes), config.packets_per_transfer,
                                 &LibusbDevice::onTransfer, this, config.timeout_ms);
        libusb_set_iso_packet_lengths(t, static_cast<unsigned>(config.bytes_per_packet));
      } else {
        libusb_fill_bulk_transfer(t, handle_, config.endpoint, pool->buffers.back().data(),
                                  static_cast<int>(bytes), &LibusbDevice::onTransfer, this,
                                  config.timeout_ms);
      }
    }
    Pool* p = pool.get();
    {
      const std::lock_guard lock(mutex_);
      stopping_ = false;
      pools_.push_back(std::move(pool));
      for (libusb_transfer* t : p->transfers) {
        pool_of_[t] = p;
        if (const int r = libusb_submit_transfer(t); r != 0) {
          submit_error_ = usbError(name_, "submit to endpoint 0x" + hex2(config.endpoint), r);
          break;
        }
        ++p->in_flight;
      }
    }
    if (submit_error_) {
      Error e = *submit_error_;
      submit_error_.reset();
      stopStreams();
      return e;
    }
    return Ok{};
  }

  void stopStreams() override {
    std::unique_lock lock(mutex_);
    if (pools_.empty()) {
      return;
    }
    stopping_ = true;
    for (auto& pool : pools_) {
      for (libusb_transfer* t : pool->transfers) {
        libusb_cancel_transfer(t);  // an error means it is not in flight
      }
    }
    // The event thread delivers the cancellations.
    idle_.wait_for(lock, std::chrono::seconds(2), [&] {
      for (auto& pool : pools_) {
        if (pool->in_flight > 0) {
          return false;
        }
      }
      return true;
    });
    for (auto& pool : pools_) {
      freePool(*pool);
    }
    pools_.clear();
    pool_of_.clear();
  }

  void setDisconnectHandler(std::function<void(const std::string&)> handler) override {
    const std::lock_guard lock(mutex_);
    disconnect_ = std::move(handler);
  }

  // Event thread.
  void departed(const std::string& reason) {
    std::function<void(const std::string&)> handler;
    {
      const std::lock_guard lock(mutex_);
      handler = std::move(disconnect_);
      disconnect_ = nullptr;
    }
    if (handler) {
      handler(reason);
    }
  }

 private:
  Status check(int r, const std::string& call) {
    return r != 0 ? Status(usbError(name_, call, r)) : Status(Ok{});
  }

  static void freePool(Pool& pool) {
    for (libusb_transfer* t : pool.transfers) {
      libusb_free_transfer(t);
    }
    pool.transfers.clear();
  }

  static void LIBUSB_CALL onTransfer(libusb_transfer* t) {
    static_cast<LibusbDevice*>(t->user_data)->completed(t);
  }

  void completed(libusb_transfer* t) {
    Pool* pool = nullptr;
    bool stopping = false;
    {
      const std::lock_guard lock(mutex_);
      const auto it = pool_of_.find(t);
      if (it == pool_of_.end()) {
        return;  // its pool was given up on after the stop timeout
      }
      pool = it->second;
      stopping = stopping_;
    }
    const TransferStatus status = statusOfTransfer(t->status);
    if (!stopping && status != TransferStatus::Cancelled) {
      CompletedTransfer done;
      done.endpoint = pool->config.endpoint;
      done.status = status;
      if (pool->config.isochronous) {
        for (int i = 0; i < t->num_iso_packets; ++i) {
          pool->packets[static_cast<size_t>(i)] = IsoPacketResult{
              t->iso_packet_desc[i].actual_length, statusOfTransfer(t->iso_packet_desc[i].status)};
        }
        done.data = std::span<const uint8_t>(t->buffer, static_cast<size_t>(t->length));
        done.packet_stride = pool->config.bytes_per_packet;
        done.packets = pool->packets;
      } else {
        done.data = std::span<const uint8_t>(t->buffer, static_cast<size_t>(t->actual_length));
      }
      pool->callback(done);
    }
    bool resubmitted = false;
    {
      const std::lock_guard lock(mutex_);
      if (!stopping_ && status != TransferStatus::NoDevice) {
        resubmitted = libusb_submit_transfer(t) == 0;
      }
      if (!resubmitted) {
        --pool->in_flight;
      }
    }
    if (!resubmitted) {
      idle_.notify_all();
      if (status == TransferStatus::NoDevice) {
        departed(name_ + ": endpoint 0x" + hex2(pool->config.endpoint) + ": device gone");
      }
    }
  }

  std::shared_ptr<LibusbTransport::Impl> transport_;
  libusb_device_handle* handle_;
  libusb_device* device_;
  UsbDeviceInfo info_;
  std::string name_;

  std::mutex mutex_;
  std::condition_variable idle_;
  bool stopping_ = false;
  std::vector<std::unique_ptr<Pool>> pools_;
  std::map<libusb_transfer*, Pool*> pool_of_;
  std::optional<Error> submit_error_;
  std::function<void(const std::string&)> disconnect_;
};

int LIBUSB_CALL onHotplug(libusb_context* /*ctx*/, libusb_device* device,
                          libusb_hotplug_event event, void* user_data) {
  if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT) {
    static_cast<LibusbTransport::Impl*>(user_data)->departed(device);
  }
  return 0;  // stay registered
}

}  // namespace

void LibusbTransport::Impl::departed(libusb_device* device) {
  std::vector<LibusbDevice*> gone;
  {
    const std::lock_guard lock(mutex);
    for (LibusbDevice* d : open_devices) {
      if (d->device() == device) {
        gone.push_back(d);
      }
    }
  }
  for (LibusbDevice* d : gone) {
    d->departed(d->name() + ": device unplugged");
  }
}

LibusbTransport::LibusbTransport(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

LibusbTransport::~LibusbTransport() = default;

Result<std::shared_ptr<LibusbTransport>> LibusbTransport::create() {
  auto impl = std::make_shared<Impl>();
  if (const int r = libusb_init(&impl->ctx); r != 0) {
    impl->ctx = nullptr;
    return Error::device(std::string("libusb: cannot initialise: ") + libusb_error_name(r));
  }
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) != 0) {
    impl->has_hotplug = libusb_hotplug_register_callback(
                            impl->ctx, LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT, LIBUSB_HOTPLUG_NO_FLAGS,
                            kMicrosoftVendorId, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
                            &onHotplug, impl.get(), &impl->hotplug) == LIBUSB_SUCCESS;
  }
  Impl* raw = impl.get();
  impl->event_thread = std::thread([raw] {
    while (!raw->stop) {
      timeval tv{0, 100'000};
      libusb_handle_events_timeout_completed(raw->ctx, &tv, nullptr);
    }
  });
  return std::shared_ptr<LibusbTransport>(new LibusbTransport(std::move(impl)));
}

std::vector<UsbDeviceInfo> LibusbTransport::enumerate() {
  std::vector<UsbDeviceInfo> found;
  ssize_t count = 0;
  DeviceList list = deviceList(impl_->ctx, count);
  for (ssize_t i = 0; i < count; ++i) {
    libusb_device* device = list.get()[i];
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(device, &d) != 0 || !isKinect2(d)) {
      continue;
    }
    UsbDeviceInfo info = describe(device, d);
    libusb_device_handle* handle = nullptr;
    if (const int r = libusb_open(device, &handle); r != 0) {
      info.problem = r == LIBUSB_ERROR_ACCESS
                         ? "no access to " + deviceName(info) + ": install the udev rule"
                         : deviceName(info) + ": cannot open: " + libusb_error_name(r);
    } else {
      info.serial = readSerial(handle, d);
      libusb_close(handle);
    }
    found.push_back(std::move(info));
  }
  return found;
}

Result<std::unique_ptr<UsbDevice>> LibusbTransport::open(const std::string& serial) {
  // Finds the device and opens it, with up to 10 tries 100 ms apart.
  auto find_and_open = [&](bool reset) -> Result<std::unique_ptr<UsbDevice>> {
    for (int attempt = 0;; ++attempt) {
      ssize_t count = 0;
      DeviceList list = deviceList(impl_->ctx, count);
      std::string last_problem;
      for (ssize_t i = 0; i < count; ++i) {
        libusb_device* device = list.get()[i];
        libusb_device_descriptor d{};
        if (libusb_get_device_descriptor(device, &d) != 0 || !isKinect2(d)) {
          continue;
        }
        UsbDeviceInfo info = describe(device, d);
        libusb_device_handle* handle = nullptr;
        if (const int r = libusb_open(device, &handle); r != 0) {
          last_problem = r == LIBUSB_ERROR_ACCESS
                             ? "no access to " + deviceName(info) + ": install the udev rule"
                             : deviceName(info) + ": cannot open: " + libusb_error_name(r);
          if (r == LIBUSB_ERROR_ACCESS) {
            return Error::device(last_problem);
          }
          continue;
        }
        info.serial = readSerial(handle, d);
        if (!serial.empty() && info.serial != serial) {
          libusb_close(handle);
          continue;
        }
        if (reset) {
          const int r = libusb_reset_device(handle);
          if (r == LIBUSB_ERROR_NOT_FOUND) {
            libusb_close(handle);
            return Error::device("re-enumerated");
          }
          if (r != 0) {
            libusb_close(handle);
            return usbError(deviceName(info), "reset", r);
          }
        }
        return std::unique_ptr<UsbDevice>(
            std::make_unique<LibusbDevice>(impl_, handle, std::move(info)));
      }
      // Only an open that failed ("unavailable right now") is worth another try.
      if (last_problem.empty()) {
        return Error::device("no Kinect v2" +
                             (serial.empty() ? std::string() : " with serial " + serial) +
                             " attached");
      }
      if (attempt >= 9) {
        return Error::device(last_problem);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  };
  Result<std::unique_ptr<UsbDevice>> opened = find_and_open(true);
  if (!opened && opened.error().message == "re-enumerated") {
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    return find_and_open(false);
  }
  return opened;
}

}  // namespace lenslet::hal::kinect2

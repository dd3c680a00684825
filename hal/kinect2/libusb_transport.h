#pragma once
// The real USB transport over libusb-1.0. One libusb context and one event
// thread (libusb_handle_events_timeout_completed, 100 ms) per transport;
// hotplug departures are reported where libusb supports hotplug, and any
// transfer that ends with NO_DEVICE reports the departure as well.
//
// Open (docs/spec/kinect2-usb.md §1.5 steps 1-3): enumerate by vendor:product, match the serial
// string descriptor, libusb_open with up to 10 tries 100 ms apart, then
// libusb_reset_device; if the reset makes the device re-enumerate
// (LIBUSB_ERROR_NOT_FOUND), wait 1 s, find it again and open it without
// another reset.

#include <memory>

#include "hal/kinect2/usb_transport.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::kinect2 {

class LibusbTransport final : public UsbTransport,
                              public std::enable_shared_from_this<LibusbTransport> {
 public:
  // An Error if libusb cannot be initialised.
  static Result<std::shared_ptr<LibusbTransport>> create();
  ~LibusbTransport() override;

  std::vector<UsbDeviceInfo> enumerate() override;
  Result<std::unique_ptr<UsbDevice>> open(const std::string& serial) override;

  struct Impl;

 private:
  explicit LibusbTransport(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

}  // namespace lenslet::hal::kinect2

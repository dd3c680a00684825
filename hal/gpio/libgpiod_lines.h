#pragma once
// GpioLines over libgpiod 1.6 (the v1 C API, GPIO character device uAPI v1).
//
// Each requested line holds its own handle on its chip (chips may be opened
// several times), so lines are independent and released on destruction.
// Event fds are switched to O_NONBLOCK so that readEvents() never blocks.
// Event timestamps are the kernel's: CLOCK_MONOTONIC since Linux 5.7
// (Debian 12 runs 6.1), which eventClockNowNs() reads.
//
// Not covered by CI (no /dev/gpiochip* there): the logic above this class
// is tested through tests/support/fake_gpio_lines.h.

#include <memory>
#include <string>

#include "hal/gpio/gpio_lines.h"

namespace lenslet::hal::gpio {

class LibgpiodLines final : public GpioLines {
 public:
  Result<std::unique_ptr<GpioLine>> requestInput(const LineAddress& address,
                                                 const InputConfig& config,
                                                 const std::string& consumer,
                                                 LineFault* fault = nullptr) override;
  Result<std::unique_ptr<GpioLine>> requestOutput(const LineAddress& address,
                                                  const OutputConfig& config,
                                                  const std::string& consumer,
                                                  LineFault* fault = nullptr) override;
  int64_t eventClockNowNs() const override;
};

}  // namespace lenslet::hal::gpio

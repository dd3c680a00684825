#pragma once
// The GPIO buttons: a ButtonInput whose buttons are GPIO lines, requested
// for both edges (active-low, pull-up by default) through the GpioLines
// boundary (gpio_lines.h; libgpiod 1.6 in the service, a fake in tests).
// Optional LED lines, one per preset, show the active preset.
//
// How edges become RawEdges: each line's event fd sits in the base class's
// poll group; readRawEdges() drains the events and reports the logical level
// after each edge (the kernel applies active-low) with the kernel's
// timestamp moved onto the buttons' Clock (the offset between the two
// clocks is measured at start; it is exactly 0 when both are
// CLOCK_MONOTONIC, as with hal::SteadyClock). The base class debounces.
//
// Faults:
//  - A button held at start is read at start and reported as pressed then,
//    so it shows as Press (and LongPress), not as a Release later.
//  - The kernel's per-line event fifo holds 16 events and drops newer ones
//    in a bounce storm: after reading events the level is read too, and a
//    level that differs from the last edge is reported as an edge at "now".
//  - A chip that refuses bias: the line is requested without bias and a
//    warning says so (an external pull resistor is then needed).
//  - A line whose events cannot be read (chip removed): a warning, and the
//    line is no longer watched (the button reads as stuck in its state).
//
// Settings ([buttons.gpiod]):
//   settle_ms = 20                # debounce settle time, 1 .. 1000
//   long_press_ms = 1000          # settle_ms < long_press_ms <= 60000
//   consumer = "lenslet"          # the name gpioinfo shows as the lines' user
//   [[buttons.gpiod.line]]        # one per button, at least one
//   button = "preset1"            # the button's name, unique
//   line = "BUTTON_1"             # the line's name (searched on every chip), or
//   # chip = "gpiochip0"          # chip (name, path, label or number) and
//   # offset = 17                 # offset on it, 0 .. 65535
//   active_low = true             # pressed = electrically low (default)
//   bias = "pull-up"              # "pull-up" (default), "pull-down", "disable", "as-is"
//   [[buttons.gpiod.led]]         # optional, at most one per preset
//   preset = 1                    # 1-based preset index, 1 .. 100
//   line = "LED_1"                # or chip + offset, as above
//   active_low = false            # lit = electrically low (default false)
// A line may appear only once (among buttons and LEDs).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hal/backend_registry.h"
#include "hal/buttons.h"
#include "hal/gpio/gpio_lines.h"
#include "hal/unique_fd.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::gpio {

struct GpioButtonLine {
  std::string button;
  LineAddress line;
  InputConfig input;
};

struct GpioLed {
  size_t preset = 0;  // 0-based, as showActivePreset() counts
  LineAddress line;
  bool active_low = false;
};

struct GpioButtonsOptions {
  std::vector<GpioButtonLine> buttons;
  std::vector<GpioLed> leds;
  DebounceConfig debounce;
  std::string consumer = "lenslet";
};

// Parses [buttons.gpiod] (keys above). Errors name file:line:key.
// Runs on: any thread (start-up).
Result<GpioButtonsOptions> parseGpioButtonsSettings(const BackendContext& ctx);

class GpioButtons final : public ButtonInput {
 public:
  // Throws std::invalid_argument for duplicate or empty button names or a
  // bad debounce config; std::runtime_error if fds cannot be created.
  GpioButtons(Clock& clock, std::shared_ptr<GpioLines> lines, GpioButtonsOptions options);
  ~GpioButtons() override;

  // The "gpiod" backend's factory, over libgpiod.
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<ButtonInput>> create(const BackendContext& ctx);
  // The same over the given lines (tests).
  static Result<std::unique_ptr<ButtonInput>> create(const BackendContext& ctx,
                                                     std::shared_ptr<GpioLines> lines);

  // Lights the LED of preset `index` and darkens the others (nullopt: all
  // dark). Remembered while stopped and applied at start. The first error
  // is returned; the other LEDs are still set.
  // Runs on: event loop.
  Status showActivePreset(std::optional<size_t> index) override;

 protected:
  Status startDevice() override;
  void stopDevice() override;
  void readRawEdges(std::vector<RawEdge>& out) override;

 private:
  struct Button {
    std::unique_ptr<GpioLine> line;  // null while stopped, or once lost
    bool level = false;              // the last level reported
  };
  struct Led {
    std::unique_ptr<GpioLine> line;
  };

  Status requestButton(size_t index);
  Status setLeds();
  void releaseAll();
  // Through the category "gpio" (hal/log.h): bias refused, a line lost.
  void warn(const std::string& message) const;
  int64_t measureClockOffset() const;

  std::shared_ptr<GpioLines> lines_;
  GpioButtonsOptions options_;
  std::vector<Button> buttons_;
  std::vector<Led> leds_;
  std::optional<size_t> active_preset_;
  int64_t offset_ns_ = 0;         // buttons' clock minus the event clock
  UniqueFd initial_fd_;           // readable while initial_ holds edges
  std::vector<RawEdge> initial_;  // levels read at start
  std::vector<LineEvent> scratch_;
};

}  // namespace lenslet::hal::gpio

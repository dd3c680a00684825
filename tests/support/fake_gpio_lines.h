#pragma once
// A fake of the GPIO line boundary (hal/gpio/gpio_lines.h): chips with named
// lines, lines held by another consumer, chips that refuse bias, and
// electrical levels a test drives. A requested input line behaves like the
// kernel's: each level change queues an edge event (logical, active-low
// applied) with a timestamp on the fake's device clock, in a 16-entry fifo
// that drops the newest events when full, behind an eventfd that is readable
// while events wait. Output lines show the level they drive.
//
// The device clock is the test's Clock plus a fixed offset, so tests can
// check that timestamps are moved onto the buttons' clock.
//
// Lines stay electrically high until driven (an open button on a pull-up).
// Not thread-safe: one test thread.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hal/clock.h"
#include "hal/gpio/gpio_lines.h"
#include "hal/unique_fd.h"

namespace lenslet::testing {

class FakeGpioLines final : public hal::gpio::GpioLines {
 public:
  static constexpr size_t kFifoSize = 16;

  explicit FakeGpioLines(const hal::Clock& clock, int64_t device_offset_ns = 0);
  ~FakeGpioLines() override;

  // Set-up. Chips are found by name ("gpiochip0") or label.
  void addChip(const std::string& name, unsigned lines, bool supports_bias = true,
               const std::string& label = "");
  void nameLine(const std::string& chip, unsigned offset, const std::string& name);
  // Another process holds the line.
  void holdLine(const std::string& chip, unsigned offset, const std::string& consumer);
  // Reads (and writes) of the line fail from now on, as when the chip is
  // unplugged; its event fd turns readable so that the reader notices.
  void breakLine(const std::string& chip, unsigned offset, const std::string& message);

  // Drives the electrical level (true = high) at device time `device_ns`
  // (default: now); a requested input line queues an edge if it changed.
  void drive(const std::string& chip, unsigned offset, bool high,
             std::optional<int64_t> device_ns = std::nullopt);
  int64_t deviceNowNs() const;

  // What we requested: the input config granted (nullopt if the line is not
  // our input), the electrical level of our output (nullopt if not our
  // output), the holder ("" if free), and the events waiting.
  std::optional<hal::gpio::InputConfig> inputConfig(const std::string& chip, unsigned offset) const;
  std::optional<bool> outputHigh(const std::string& chip, unsigned offset) const;
  std::string consumer(const std::string& chip, unsigned offset) const;
  // The electrical level, whoever drives it (an output keeps its last level).
  bool isHigh(const std::string& chip, unsigned offset) const;
  size_t queuedEvents(const std::string& chip, unsigned offset) const;
  // Every request made, granted or not: "input gpiochip0:17 pull-up active-low".
  const std::vector<std::string>& requestLog() const;

  // GpioLines.
  Result<std::unique_ptr<hal::gpio::GpioLine>> requestInput(
      const hal::gpio::LineAddress& address, const hal::gpio::InputConfig& config,
      const std::string& consumer, hal::gpio::LineFault* fault = nullptr) override;
  Result<std::unique_ptr<hal::gpio::GpioLine>> requestOutput(
      const hal::gpio::LineAddress& address, const hal::gpio::OutputConfig& config,
      const std::string& consumer, hal::gpio::LineFault* fault = nullptr) override;
  int64_t eventClockNowNs() const override { return deviceNowNs(); }

  struct Line;
  struct Chip;
  struct State;

 private:
  Line& line(const std::string& chip, unsigned offset) const;
  Result<Line*> find(const hal::gpio::LineAddress& address, hal::gpio::LineFault* fault,
                     const Chip** chip) const;

  const hal::Clock& clock_;
  const int64_t device_offset_ns_;
  std::shared_ptr<State> state_;
};

}  // namespace lenslet::testing

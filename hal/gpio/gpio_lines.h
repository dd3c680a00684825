#pragma once
// The thin boundary between the GPIO buttons and the kernel's GPIO lines:
// find a line (by name on any chip, or by chip and offset), request it as an
// edge-reporting input or as an output, read its events and its level, set
// its value. LibgpiodLines (libgpiod_lines.h) implements it over libgpiod
// 1.6; tests use a fake (tests/support/fake_gpio_lines.h). Everything above
// this boundary (GpioButtons) is tested through the fake.
//
// Levels and edges are logical: the kernel applies active-low, so "true" /
// Rising mean "active" (a button pressed, an LED lit).
//
// Threads: one owner (the event loop); not thread-safe.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet::hal::gpio {

enum class Bias { AsIs, PullUp, PullDown, Disable };

// "as-is", "pull-up", "pull-down", "disable" (the config spelling).
const char* toString(Bias bias);

// Where a line is: by name (the first line of that name, searching every
// chip), or, when name is empty, by chip (name "gpiochip0", path, label or
// number) and offset.
struct LineAddress {
  std::string name;
  std::string chip;
  unsigned offset = 0;

  bool byName() const { return !name.empty(); }
  // "BUTTON_1" or "gpiochip0:17": how the configuration named it.
  std::string toString() const;
  bool operator==(const LineAddress&) const = default;
};

// How a requested line names itself in messages: "gpiochip0:17", and the
// line's name in brackets when it has one: "gpiochip0:17 (BUTTON_1)".
std::string describeLine(std::string_view chip, unsigned offset, std::string_view name);

struct InputConfig {
  bool active_low = true;
  Bias bias = Bias::PullUp;
  bool operator==(const InputConfig&) const = default;
};

struct OutputConfig {
  bool active_low = false;
  bool initial = false;  // logical value at request
};

enum class Edge { Rising, Falling };  // logical: Rising = became active

struct LineEvent {
  Edge edge = Edge::Rising;
  int64_t timestamp_ns = 0;  // the kernel's stamp, on eventClockNowNs()'s clock
};

// Why a request failed, so that the caller can react (retry without bias).
enum class LineFault { None, NotFound, Busy, BiasUnsupported, Failed };

// One requested line. Destroying it releases the line.
class GpioLine {
 public:
  virtual ~GpioLine() = default;

  // describeLine() of this line, for messages.
  virtual const std::string& where() const = 0;

  // Input lines: a non-blocking fd, readable while events wait. Outputs: -1.
  virtual int eventFd() const = 0;

  // Appends the waiting events, oldest first, without blocking; afterwards
  // eventFd() is unreadable until the next edge. An Error if the line is
  // gone (chip removed) or the read fails.
  virtual Status readEvents(std::vector<LineEvent>& out) = 0;

  // The logical level now.
  virtual Result<bool> value() = 0;

  // Output lines: drives the logical value.
  virtual Status setValue(bool active) = 0;
};

class GpioLines {
 public:
  virtual ~GpioLines() = default;

  // Requests `address` as an input reporting both edges. On failure, `fault`
  // (if given) says why: NotFound, Busy (the message names the holder, e.g.
  // "gpiochip0:17: busy (used by 'foo')"), BiasUnsupported (the chip or
  // kernel refuses config.bias; retrying with Bias::AsIs may work).
  virtual Result<std::unique_ptr<GpioLine>> requestInput(const LineAddress& address,
                                                         const InputConfig& config,
                                                         const std::string& consumer,
                                                         LineFault* fault = nullptr) = 0;

  // Requests `address` as an output, driven to config.initial.
  virtual Result<std::unique_ptr<GpioLine>> requestOutput(const LineAddress& address,
                                                          const OutputConfig& config,
                                                          const std::string& consumer,
                                                          LineFault* fault = nullptr) = 0;

  // Now on the clock that stamps LineEvent::timestamp_ns (CLOCK_MONOTONIC
  // for the kernel since Linux 5.7).
  virtual int64_t eventClockNowNs() const = 0;
};

}  // namespace lenslet::hal::gpio

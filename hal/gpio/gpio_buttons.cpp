#include "hal/gpio/gpio_buttons.h"

#include <stdexcept>
#include <utility>

#include "hal/gpio/libgpiod_lines.h"
#include "hal/log.h"

namespace lenslet::hal::gpio {

// Named "gpio" for thresholds; the journal lines keep their "gpio buttons:".
LENSLET_LOG_DEFINE_CATEGORY(Gpio, "gpio", "gpio buttons")

namespace {

std::vector<std::string> namesOf(const GpioButtonsOptions& options) {
  std::vector<std::string> names;
  names.reserve(options.buttons.size());
  for (const GpioButtonLine& b : options.buttons) {
    names.push_back(b.button);
  }
  return names;
}

std::string inQuotes(const std::string& text) {
  std::string out("'");
  out.append(text).append("'");
  return out;
}

}  // namespace

GpioButtons::GpioButtons(Clock& clock, std::shared_ptr<GpioLines> lines, GpioButtonsOptions options)
    : ButtonInput(clock, namesOf(options), options.debounce),
      lines_(std::move(lines)),
      options_(std::move(options)),
      buttons_(options_.buttons.size()),
      leds_(options_.leds.size()) {
  if (!lines_) {
    throw std::invalid_argument("GpioButtons: no GPIO lines");
  }
  Result<UniqueFd> fd = makeEventFd();
  if (!fd) {
    throw std::runtime_error("gpio buttons: " + fd.error().message);
  }
  initial_fd_ = std::move(fd).value();
}

GpioButtons::~GpioButtons() {
  stop();
}

Result<std::unique_ptr<ButtonInput>> GpioButtons::create(const BackendContext& ctx) {
  return create(ctx, std::make_shared<LibgpiodLines>());
}

Result<std::unique_ptr<ButtonInput>> GpioButtons::create(const BackendContext& ctx,
                                                         std::shared_ptr<GpioLines> lines) {
  Result<GpioButtonsOptions> options = parseGpioButtonsSettings(ctx);
  if (!options) {
    return options.error();
  }
  return std::unique_ptr<ButtonInput>(
      std::make_unique<GpioButtons>(ctx.clock, std::move(lines), std::move(options).value()));
}

Status GpioButtons::showActivePreset(std::optional<size_t> index) {
  active_preset_ = index;
  if (!running()) {
    return Ok{};
  }
  return setLeds();
}

Status GpioButtons::startDevice() {
  offset_ns_ = measureClockOffset();
  initial_.clear();
  drainEventFd(initial_fd_.get());
  if (Status status = watchFd(initial_fd_.get()); !status) {
    return status;
  }
  for (size_t i = 0; i < buttons_.size(); ++i) {
    if (Status status = requestButton(i); !status) {
      releaseAll();
      return status;
    }
  }
  for (size_t i = 0; i < leds_.size(); ++i) {
    const GpioLed& spec = options_.leds[i];
    const OutputConfig config{spec.active_low, active_preset_ == spec.preset};
    Result<std::unique_ptr<GpioLine>> line =
        lines_->requestOutput(spec.line, config, options_.consumer);
    if (!line) {
      releaseAll();
      return Error::device("LED of preset " + std::to_string(spec.preset + 1) + ": " +
                           line.error().message);
    }
    leds_[i].line = std::move(line).value();
  }
  if (!initial_.empty()) {
    signalEventFd(initial_fd_.get());
  }
  return Ok{};
}

Status GpioButtons::requestButton(size_t index) {
  const GpioButtonLine& spec = options_.buttons[index];
  LineFault fault = LineFault::None;
  Result<std::unique_ptr<GpioLine>> line =
      lines_->requestInput(spec.line, spec.input, options_.consumer, &fault);
  if (!line && fault == LineFault::BiasUnsupported && spec.input.bias != Bias::AsIs) {
    InputConfig without_bias = spec.input;
    without_bias.bias = Bias::AsIs;
    line = lines_->requestInput(spec.line, without_bias, options_.consumer, &fault);
    if (line) {
      const std::string advice =
          spec.input.bias == Bias::Disable
              ? "using the line as it is"
              : std::string("using the line without bias (fit an external ") +
                    toString(spec.input.bias) + " resistor)";
      warn("button " + inQuotes(spec.button) + " on " + (*line)->where() +
           ": the chip refuses bias " + toString(spec.input.bias) + "; " + advice);
    }
  }
  if (!line) {
    return Error::device("button " + inQuotes(spec.button) + ": " + line.error().message);
  }
  std::unique_ptr<GpioLine> requested = std::move(line).value();
  const Result<bool> level = requested->value();
  if (!level) {
    return Error::device("button " + inQuotes(spec.button) + ": " + level.error().message);
  }
  if (Status status = watchFd(requested->eventFd()); !status) {
    return Error::device("button " + inQuotes(spec.button) + ": " + requested->where() + ": " +
                         status.error().message);
  }
  buttons_[index] = Button{std::move(requested), *level};
  if (*level && (spec.input.bias == Bias::PullUp || spec.input.bias == Bias::PullDown)) {
    // Linux 6.1 lets a chip that cannot bias accept the request silently,
    // so a button with no resistor floats and may read pressed. A released
    // button reads released once the bias works: say what to check.
    warn("button " + inQuotes(spec.button) + " on " + buttons_[index].line->where() +
         " reads pressed at start: held, stuck, or floating (a chip that cannot bias may accept "
         "the " +
         toString(spec.input.bias) + " request without applying it; fit an external " +
         toString(spec.input.bias) + " resistor if it reads pressed while released)");
  }
  if (*level) {
    // Held at start: the debouncers start released, so report it.
    initial_.push_back(RawEdge{index, true, clock().nowNs()});
  }
  return Ok{};
}

Status GpioButtons::setLeds() {
  std::optional<Error> first;
  for (size_t i = 0; i < leds_.size(); ++i) {
    if (!leds_[i].line) {
      continue;
    }
    const size_t preset = options_.leds[i].preset;
    if (Status status = leds_[i].line->setValue(active_preset_ == preset); !status && !first) {
      first = Error::device("LED of preset " + std::to_string(preset + 1) + ": " +
                            status.error().message);
    }
  }
  if (first) {
    return *first;
  }
  return Ok{};
}

void GpioButtons::stopDevice() {
  releaseAll();
}

void GpioButtons::releaseAll() {
  for (Button& b : buttons_) {
    if (b.line) {
      [[maybe_unused]] const Status status = unwatchFd(b.line->eventFd());
      b.line.reset();
    }
  }
  for (Led& led : leds_) {
    if (led.line) {
      [[maybe_unused]] const Status status = led.line->setValue(false);  // dark when not ours
      led.line.reset();
    }
  }
  [[maybe_unused]] const Status status = unwatchFd(initial_fd_.get());
  initial_.clear();
  drainEventFd(initial_fd_.get());
}

void GpioButtons::readRawEdges(std::vector<RawEdge>& out) {
  out.insert(out.end(), initial_.begin(), initial_.end());
  initial_.clear();
  drainEventFd(initial_fd_.get());
  for (size_t i = 0; i < buttons_.size(); ++i) {
    Button& b = buttons_[i];
    if (!b.line) {
      continue;
    }
    scratch_.clear();
    const Status read = b.line->readEvents(scratch_);
    for (const LineEvent& e : scratch_) {
      b.level = e.edge == Edge::Rising;
      out.push_back(RawEdge{i, b.level, e.timestamp_ns + offset_ns_});
    }
    if (!read) {
      warn("button " + inQuotes(options_.buttons[i].button) + ": " + read.error().message +
           "; no longer watching the line");
      [[maybe_unused]] const Status status = unwatchFd(b.line->eventFd());
      b.line.reset();
      continue;
    }
    if (scratch_.empty()) {
      continue;
    }
    // A full kernel fifo drops the newest edges: trust the level.
    if (const Result<bool> level = b.line->value(); level && *level != b.level) {
      b.level = *level;
      out.push_back(RawEdge{i, b.level, clock().nowNs()});
    }
  }
}

void GpioButtons::warn(const std::string& message) const {
  logMessage(logGpio(), LogLevel::Warning, message);
}

int64_t GpioButtons::measureClockOffset() const {
  // Bracket one read of the event clock between two of ours: on the same
  // clock the read falls inside, and the offset is exactly 0.
  const int64_t before = clock().nowNs();
  const int64_t event_now = lines_->eventClockNowNs();
  const int64_t after = clock().nowNs();
  if (before <= event_now && event_now <= after) {
    return 0;
  }
  return before + (after - before) / 2 - event_now;
}

}  // namespace lenslet::hal::gpio

#include "tests/support/fake_gpio_lines.h"

#include <stdexcept>
#include <utility>

namespace lenslet::testing {

using hal::gpio::Bias;
using hal::gpio::Edge;
using hal::gpio::GpioLine;
using hal::gpio::InputConfig;
using hal::gpio::LineAddress;
using hal::gpio::LineEvent;
using hal::gpio::LineFault;
using hal::gpio::OutputConfig;

struct FakeGpioLines::Line {
  enum class Role { Free, Input, Output };
  std::string where;  // describeLine()
  std::string name;
  bool high = true;
  std::string consumer;
  Role role = Role::Free;
  InputConfig input;
  bool output_active_low = false;
  bool output_active = false;
  std::deque<LineEvent> fifo;
  hal::UniqueFd fd;
  std::optional<std::string> broken;
};

struct FakeGpioLines::Chip {
  std::string name;
  std::string label;
  bool supports_bias = true;
  std::deque<Line> lines;
};

struct FakeGpioLines::State {
  std::deque<Chip> chips;
  std::vector<std::string> log;
};

namespace {

class FakeLine final : public GpioLine {
 public:
  FakeLine(std::shared_ptr<FakeGpioLines::State> state, FakeGpioLines::Line* line)
      : state_(std::move(state)), line_(line) {}
  ~FakeLine() override {
    line_->consumer.clear();
    line_->role = FakeGpioLines::Line::Role::Free;
    line_->fifo.clear();
    line_->fd.reset();
  }
  FakeLine(const FakeLine&) = delete;
  FakeLine& operator=(const FakeLine&) = delete;

  const std::string& where() const override { return line_->where; }
  int eventFd() const override {
    return line_->role == FakeGpioLines::Line::Role::Input ? line_->fd.get() : -1;
  }
  Status readEvents(std::vector<LineEvent>& out) override {
    if (line_->broken) {
      return Error::device(line_->where + ": " + *line_->broken);
    }
    out.insert(out.end(), line_->fifo.begin(), line_->fifo.end());
    line_->fifo.clear();
    hal::drainEventFd(line_->fd.get());
    return Ok{};
  }
  Result<bool> value() override {
    if (line_->broken) {
      return Error::device(line_->where + ": " + *line_->broken);
    }
    if (line_->role == FakeGpioLines::Line::Role::Output) {
      return line_->output_active;
    }
    return line_->high != line_->input.active_low;
  }
  Status setValue(bool active) override {
    if (line_->broken) {
      return Error::device(line_->where + ": " + *line_->broken);
    }
    if (line_->role != FakeGpioLines::Line::Role::Output) {
      return Error::device(line_->where + ": not an output");
    }
    line_->output_active = active;
    line_->high = active != line_->output_active_low;
    return Ok{};
  }

 private:
  std::shared_ptr<FakeGpioLines::State> state_;  // keeps line_ alive
  FakeGpioLines::Line* line_;
};

void setFault(LineFault* fault, LineFault why) {
  if (fault != nullptr) {
    *fault = why;
  }
}

}  // namespace

FakeGpioLines::FakeGpioLines(const hal::Clock& clock, int64_t device_offset_ns)
    : clock_(clock), device_offset_ns_(device_offset_ns), state_(std::make_shared<State>()) {}

FakeGpioLines::~FakeGpioLines() = default;

void FakeGpioLines::addChip(const std::string& name, unsigned lines, bool supports_bias,
                            const std::string& label) {
  Chip& chip = state_->chips.emplace_back();
  chip.name = name;
  chip.label = label;
  chip.supports_bias = supports_bias;
  for (unsigned i = 0; i < lines; ++i) {
    chip.lines.emplace_back().where = hal::gpio::describeLine(name, i, "");
  }
}

FakeGpioLines::Line& FakeGpioLines::line(const std::string& chip, unsigned offset) const {
  for (Chip& c : state_->chips) {
    if (c.name == chip && offset < c.lines.size()) {
      return c.lines[offset];
    }
  }
  throw std::logic_error("FakeGpioLines: no line " + chip + ":" + std::to_string(offset));
}

void FakeGpioLines::nameLine(const std::string& chip, unsigned offset, const std::string& name) {
  Line& l = line(chip, offset);
  l.name = name;
  l.where = hal::gpio::describeLine(chip, offset, name);
}

void FakeGpioLines::holdLine(const std::string& chip, unsigned offset,
                             const std::string& consumer) {
  line(chip, offset).consumer = consumer;
}

void FakeGpioLines::breakLine(const std::string& chip, unsigned offset,
                              const std::string& message) {
  Line& l = line(chip, offset);
  l.broken = message;
  if (l.fd.isValid()) {
    hal::signalEventFd(l.fd.get());
  }
}

int64_t FakeGpioLines::deviceNowNs() const {
  return clock_.nowNs() + device_offset_ns_;
}

void FakeGpioLines::drive(const std::string& chip, unsigned offset, bool high,
                          std::optional<int64_t> device_ns) {
  Line& l = line(chip, offset);
  if (l.role == Line::Role::Output) {
    throw std::logic_error("FakeGpioLines: " + l.where + " is an output");
  }
  if (l.high == high) {
    return;
  }
  l.high = high;
  if (l.role != Line::Role::Input) {
    return;
  }
  const bool active = high != l.input.active_low;
  if (l.fifo.size() < kFifoSize) {  // the kernel drops the newest
    l.fifo.push_back(
        LineEvent{active ? Edge::Rising : Edge::Falling, device_ns.value_or(deviceNowNs())});
  }
  hal::signalEventFd(l.fd.get());
}

std::optional<InputConfig> FakeGpioLines::inputConfig(const std::string& chip,
                                                      unsigned offset) const {
  const Line& l = line(chip, offset);
  if (l.role != Line::Role::Input) {
    return std::nullopt;
  }
  return l.input;
}

std::optional<bool> FakeGpioLines::outputHigh(const std::string& chip, unsigned offset) const {
  const Line& l = line(chip, offset);
  if (l.role != Line::Role::Output) {
    return std::nullopt;
  }
  return l.high;
}

std::string FakeGpioLines::consumer(const std::string& chip, unsigned offset) const {
  return line(chip, offset).consumer;
}

bool FakeGpioLines::isHigh(const std::string& chip, unsigned offset) const {
  return line(chip, offset).high;
}

size_t FakeGpioLines::queuedEvents(const std::string& chip, unsigned offset) const {
  return line(chip, offset).fifo.size();
}

const std::vector<std::string>& FakeGpioLines::requestLog() const {
  return state_->log;
}

Result<FakeGpioLines::Line*> FakeGpioLines::find(const LineAddress& address, LineFault* fault,
                                                 const Chip** chip) const {
  for (Chip& c : state_->chips) {
    if (address.byName()) {
      for (Line& l : c.lines) {
        if (l.name == address.name) {
          *chip = &c;
          return &l;
        }
      }
    } else if (c.name == address.chip || (!c.label.empty() && c.label == address.chip)) {
      if (address.offset >= c.lines.size()) {
        setFault(fault, LineFault::NotFound);
        return Error::device(address.toString() + ": no such line (" + c.name + " has " +
                             std::to_string(c.lines.size()) + ")");
      }
      *chip = &c;
      return &c.lines[address.offset];
    }
  }
  setFault(fault, LineFault::NotFound);
  if (address.byName()) {
    return Error::device("no GPIO line named '" + address.name + "' on any chip");
  }
  return Error::device(address.chip + ": no such GPIO chip");
}

Result<std::unique_ptr<GpioLine>> FakeGpioLines::requestInput(const LineAddress& address,
                                                              const InputConfig& config,
                                                              const std::string& consumer,
                                                              LineFault* fault) {
  state_->log.push_back("input " + address.toString() + " " + hal::gpio::toString(config.bias) +
                        (config.active_low ? " active-low" : " active-high"));
  const Chip* chip = nullptr;
  Result<Line*> found = find(address, fault, &chip);
  if (!found) {
    return found.error();
  }
  Line& l = **found;
  if (!l.consumer.empty()) {
    setFault(fault, LineFault::Busy);
    return Error::device(l.where + ": busy (used by '" + l.consumer + "')");
  }
  if (config.bias != Bias::AsIs && !chip->supports_bias) {
    setFault(fault, LineFault::BiasUnsupported);
    return Error::device(l.where + ": the chip does not support bias settings");
  }
  Result<hal::UniqueFd> fd = hal::makeEventFd();
  if (!fd) {
    setFault(fault, LineFault::Failed);
    return fd.error();
  }
  l.fd = std::move(fd).value();
  l.consumer = consumer;
  l.role = Line::Role::Input;
  l.input = config;
  l.fifo.clear();
  setFault(fault, LineFault::None);
  return std::unique_ptr<GpioLine>(std::make_unique<FakeLine>(state_, &l));
}

Result<std::unique_ptr<GpioLine>> FakeGpioLines::requestOutput(const LineAddress& address,
                                                               const OutputConfig& config,
                                                               const std::string& consumer,
                                                               LineFault* fault) {
  state_->log.push_back("output " + address.toString() +
                        (config.active_low ? " active-low" : " active-high"));
  const Chip* chip = nullptr;
  Result<Line*> found = find(address, fault, &chip);
  if (!found) {
    return found.error();
  }
  Line& l = **found;
  if (!l.consumer.empty()) {
    setFault(fault, LineFault::Busy);
    return Error::device(l.where + ": busy (used by '" + l.consumer + "')");
  }
  l.consumer = consumer;
  l.role = Line::Role::Output;
  l.output_active_low = config.active_low;
  l.output_active = config.initial;
  l.high = config.initial != config.active_low;
  setFault(fault, LineFault::None);
  return std::unique_ptr<GpioLine>(std::make_unique<FakeLine>(state_, &l));
}

}  // namespace lenslet::testing

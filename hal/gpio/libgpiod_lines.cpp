#include "hal/gpio/libgpiod_lines.h"

#include <array>
#include <cerrno>
#include <cstring>
#include <utility>

#include <fcntl.h>
#include <gpiod.h>
#include <time.h>

#include "hal/unique_handle.h"

namespace lenslet::hal::gpio {
namespace {

using ChipHandle = UniqueHandle<gpiod_chip, gpiod_chip_close>;

// The kernel's internal "not supported" code, which some drivers let reach
// user space from a bias request.
constexpr int kKernelEnotsupp = 524;

// One line event fifo in the kernel holds 16 events: read them in one go.
constexpr unsigned kEventBatch = 16;

std::string errnoText(int err) {
  return std::strerror(err);
}

int biasFlag(Bias bias) {
  switch (bias) {
    case Bias::AsIs:
      return 0;
    case Bias::PullUp:
      return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
    case Bias::PullDown:
      return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
    case Bias::Disable:
      return GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
  }
  return 0;
}

int64_t toNs(const timespec& ts) {
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + static_cast<int64_t>(ts.tv_nsec);
}

class LibgpiodLine final : public GpioLine {
 public:
  LibgpiodLine(ChipHandle chip, gpiod_line* line, std::string where)
      : chip_(std::move(chip)), line_(line), where_(std::move(where)) {}

  ~LibgpiodLine() override {
    gpiod_line_release(line_);  // before the chip handle closes
  }

  LibgpiodLine(const LibgpiodLine&) = delete;
  LibgpiodLine& operator=(const LibgpiodLine&) = delete;

  Status makeNonBlocking() {
    const int fd = eventFd();
    const int flags = fd < 0 ? -1 : fcntl(fd, F_GETFL);
    if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) {
      return Error::device(where_ + ": cannot make the event fd non-blocking: " + errnoText(errno));
    }
    return Ok{};
  }

  const std::string& where() const override { return where_; }

  int eventFd() const override { return gpiod_line_event_get_fd(line_); }

  Status readEvents(std::vector<LineEvent>& out) override {
    const int fd = eventFd();
    if (fd < 0) {
      return Error::device(where_ + ": not requested for events");
    }
    std::array<gpiod_line_event, kEventBatch> batch{};
    while (true) {
      const int n = gpiod_line_event_read_fd_multiple(fd, batch.data(), kEventBatch);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) {
          return Ok{};
        }
        return Error::device(where_ + ": reading line events: " + errnoText(errno));
      }
      for (int i = 0; i < n; ++i) {
        const gpiod_line_event& e = batch[static_cast<size_t>(i)];
        out.push_back(
            LineEvent{e.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? Edge::Rising : Edge::Falling,
                      toNs(e.ts)});
      }
      if (static_cast<unsigned>(n) < kEventBatch) {
        return Ok{};
      }
    }
  }

  Result<bool> value() override {
    const int v = gpiod_line_get_value(line_);
    if (v < 0) {
      return Error::device(where_ + ": reading the level: " + errnoText(errno));
    }
    return v != 0;
  }

  Status setValue(bool active) override {
    if (gpiod_line_set_value(line_, active ? 1 : 0) < 0) {
      return Error::device(where_ + ": setting the value: " + errnoText(errno));
    }
    return Ok{};
  }

 private:
  ChipHandle chip_;
  gpiod_line* line_;  // owned by chip_
  std::string where_;
};

struct Found {
  ChipHandle chip;
  gpiod_line* line = nullptr;
  std::string where;
};

Result<Found> findLine(const LineAddress& address, LineFault* fault) {
  const auto fail = [fault](LineFault why, std::string message) {
    if (fault != nullptr) {
      *fault = why;
    }
    return Error::device(std::move(message));
  };
  Found found;
  if (address.byName()) {
    errno = 0;
    gpiod_line* line = gpiod_line_find(address.name.c_str());
    if (line == nullptr) {
      if (errno == ENOENT || errno == 0) {
        return fail(LineFault::NotFound, "no GPIO line named '" + address.name +
                                             "' on any chip (gpioinfo lists the names)");
      }
      return fail(LineFault::Failed,
                  "searching the GPIO chips for '" + address.name + "': " + errnoText(errno));
    }
    found.chip.reset(gpiod_line_get_chip(line));
    found.line = line;
  } else {
    found.chip.reset(gpiod_chip_open_lookup(address.chip.c_str()));
    if (!found.chip) {
      return fail(errno == ENOENT ? LineFault::NotFound : LineFault::Failed,
                  address.chip + ": cannot open the GPIO chip: " + errnoText(errno));
    }
    const unsigned count = gpiod_chip_num_lines(found.chip.get());
    if (address.offset >= count) {
      return fail(LineFault::NotFound, address.toString() + ": no such line (" + address.chip +
                                           " has " + std::to_string(count) + ")");
    }
    found.line = gpiod_chip_get_line(found.chip.get(), address.offset);
    if (found.line == nullptr) {
      return fail(LineFault::Failed, address.toString() + ": " + errnoText(errno));
    }
  }
  const char* name = gpiod_line_name(found.line);
  found.where = describeLine(gpiod_chip_name(found.chip.get()), gpiod_line_offset(found.line),
                             name != nullptr ? name : "");
  return found;
}

// The message and fault for a failed request (errno as the call left it).
Error requestError(const Found& found, int err, bool bias_asked, LineFault* fault) {
  LineFault why = LineFault::Failed;
  std::string message = found.where + ": ";
  if (err == EBUSY) {
    why = LineFault::Busy;
    gpiod_line_update(found.line);
    const char* consumer = gpiod_line_consumer(found.line);
    message += "busy (used by '" + std::string(consumer != nullptr ? consumer : "?") + "')";
  } else if (bias_asked && (err == EOPNOTSUPP || err == EINVAL || err == kKernelEnotsupp)) {
    // Kernels before 5.5 reject the bias flags as invalid; some drivers
    // cannot set bias at all.
    why = LineFault::BiasUnsupported;
    message += "the chip or kernel refuses the bias setting (" + errnoText(err) + ")";
  } else {
    message += "cannot request the line: " + errnoText(err);
  }
  if (fault != nullptr) {
    *fault = why;
  }
  return Error::device(std::move(message));
}

}  // namespace

Result<std::unique_ptr<GpioLine>> LibgpiodLines::requestInput(const LineAddress& address,
                                                              const InputConfig& config,
                                                              const std::string& consumer,
                                                              LineFault* fault) {
  Result<Found> found = findLine(address, fault);
  if (!found) {
    return found.error();
  }
  const int flags =
      (config.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0) | biasFlag(config.bias);
  if (gpiod_line_request_both_edges_events_flags(found->line, consumer.c_str(), flags) < 0) {
    return requestError(*found, errno, config.bias != Bias::AsIs, fault);
  }
  gpiod_line* line = found->line;
  auto requested =
      std::make_unique<LibgpiodLine>(std::move(found->chip), line, std::move(found->where));
  if (Status status = requested->makeNonBlocking(); !status) {
    if (fault != nullptr) {
      *fault = LineFault::Failed;
    }
    return status.error();
  }
  if (fault != nullptr) {
    *fault = LineFault::None;
  }
  return std::unique_ptr<GpioLine>(std::move(requested));
}

Result<std::unique_ptr<GpioLine>> LibgpiodLines::requestOutput(const LineAddress& address,
                                                               const OutputConfig& config,
                                                               const std::string& consumer,
                                                               LineFault* fault) {
  Result<Found> found = findLine(address, fault);
  if (!found) {
    return found.error();
  }
  const int flags = config.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (gpiod_line_request_output_flags(found->line, consumer.c_str(), flags,
                                      config.initial ? 1 : 0) < 0) {
    return requestError(*found, errno, false, fault);
  }
  if (fault != nullptr) {
    *fault = LineFault::None;
  }
  gpiod_line* line = found->line;
  return std::unique_ptr<GpioLine>(
      std::make_unique<LibgpiodLine>(std::move(found->chip), line, std::move(found->where)));
}

int64_t LibgpiodLines::eventClockNowNs() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return toNs(ts);
}

}  // namespace lenslet::hal::gpio

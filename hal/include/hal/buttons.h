#pragma once
// The button interface: debounced Press / Release / LongPress events through
// a pollable fd.
//
// Split of work (template method): a backend only reports raw edges, with
// the device's timestamps (GPIO line events; the simulator's script). The
// base class runs one Debouncer per button (debouncer.h), a Timer for the
// debouncers' deadlines, and the event queue, all on the event loop. So
// every backend debounces the same way, and the GPIO backend can keep its
// line fds in the event loop as docs/spec/platform.md §2 advises.
//
// Threads. The event loop calls start(), stop(), take() and polls eventFd().
// A backend's raw-edge source is either an fd the loop polls (GPIO) or its
// own thread (the simulator), which then hands edges over through an fd.
//
// Consumer contract: whenever eventFd() is readable, call take() until it
// returns nullopt. Events come in timestamp order per button; across buttons
// in the order they were decided.
//
// How faults show: bounce never shows (see debouncer.h). A stuck button
// shows as Press, one LongPress, and no Release. Events not taken pile up to
// kMaxQueued; beyond that the oldest is dropped and stats().dropped counts it.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hal/clock.h"
#include "hal/debouncer.h"
#include "hal/poll_group.h"
#include "hal/unique_fd.h"
#include "pipeline/core/result.h"

namespace lenslet::hal {

const char* toString(ButtonAction action);

struct ButtonEvent {
  std::string button;  // a name from buttonNames()
  ButtonAction action = ButtonAction::Press;
  int64_t timestamp_ns = 0;  // when it happened (see debouncer.h), on the buttons' clock
};

// A raw level change from the device: index into buttonNames(), the logical
// level after the edge (true = pressed), and the device's timestamp.
struct RawEdge {
  size_t button = 0;
  bool pressed = false;
  int64_t timestamp_ns = 0;
};

struct ButtonStats {
  uint64_t raw_edges = 0;
  uint64_t events = 0;   // events decided
  uint64_t dropped = 0;  // events lost because the queue was full
};

class ButtonInput {
 public:
  static constexpr size_t kMaxQueued = 64;

  virtual ~ButtonInput();

  ButtonInput(const ButtonInput&) = delete;
  ButtonInput& operator=(const ButtonInput&) = delete;

  // Starts reporting: resets the debouncers (all released) and the queue,
  // then startDevice(). An Error if the device cannot start. Throws
  // std::logic_error if already started.
  // Runs on: event loop.
  Status start();

  // stopDevice(), then discards what was not taken. No-op if stopped.
  // Runs on: event loop.
  void stop();

  // Runs on: event loop.
  bool running() const { return running_; }

  // Readable while an event waits, raw edges wait, or a debounce deadline is
  // due.
  // Runs on: event loop.
  int eventFd() const { return group_.fd(); }

  // The next event without blocking; nullopt if none.
  // Runs on: event loop.
  std::optional<ButtonEvent> take();

  // Runs on: any thread (fixed at construction).
  const std::vector<std::string>& buttonNames() const { return names_; }
  const DebounceConfig& debounceConfig() const { return debounce_; }

  // Runs on: event loop.
  const ButtonStats& stats() const { return stats_; }

  // Lights the indicator (LED) of preset `index` (0-based) and darkens the
  // others; nullopt darkens all. A backend without indicators ignores it.
  // Device errors are returned, never thrown.
  // Runs on: event loop.
  virtual Status showActivePreset(std::optional<size_t> index) {
    (void)index;
    return Ok();
  }

 protected:
  // `names`: the buttons, in RawEdge::button order. Throws
  // std::invalid_argument for a bad debounce config, std::runtime_error if
  // fds cannot be created.
  ButtonInput(Clock& clock, std::vector<std::string> names, DebounceConfig debounce);

  // Start producing raw edges; add the fds that signal them with watchFd().
  // Runs on: event loop (inside start()).
  virtual Status startDevice() = 0;

  // Stop producing; afterwards readRawEdges() must find nothing new.
  // Derived classes call stop() in their destructor.
  // Runs on: event loop (inside stop()).
  virtual void stopDevice() = 0;

  // Append the raw edges the device has ready, oldest first, without
  // blocking, and make the watched fds unreadable again.
  // Runs on: event loop (inside take()).
  virtual void readRawEdges(std::vector<RawEdge>& out) = 0;

  // Adds / removes a device fd to / from eventFd()'s group.
  // Runs on: event loop.
  Status watchFd(int fd) { return group_.add(fd); }
  Status unwatchFd(int fd) { return group_.remove(fd); }

  Clock& clock() const { return clock_; }

 private:
  Clock& clock_;
  const std::vector<std::string> names_;
  const DebounceConfig debounce_;
  UniqueFd ready_fd_;  // readable while queue_ is not empty
  std::unique_ptr<Timer> timer_;
  PollGroup group_;
  bool running_ = false;
  std::vector<Debouncer> debouncers_;
  std::vector<RawEdge> raw_;  // scratch
  std::deque<ButtonEvent> queue_;
  ButtonStats stats_;
};

}  // namespace lenslet::hal

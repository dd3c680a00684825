#include "hal/clock.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string>

#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

namespace lenslet::hal {
namespace {

int64_t monotonicNs() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

// libstdc++'s steady_clock is CLOCK_MONOTONIC, so its time points and
// nowNs() share an epoch.
class SteadyWaiter final : public Clock::Waiter {
 public:
  bool sleepUntil(int64_t deadline_ns, const std::stop_token& stop) override {
    const auto until = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(deadline_ns));
    std::unique_lock lock(mutex_);
    for (;;) {
      if (stop.stop_requested()) {
        return false;
      }
      if (monotonicNs() >= deadline_ns) {
        return true;
      }
      cv_.wait_until(lock, stop, until, [] { return false; });
    }
  }

 private:
  std::mutex mutex_;
  std::condition_variable_any cv_;
};

class SteadyTimer final : public Timer {
 public:
  explicit SteadyTimer(UniqueFd fd) : fd_(std::move(fd)) {}

  int fd() const override { return fd_.get(); }

  void arm(int64_t deadline_ns) override {
    // An all-zero it_value disarms, so a deadline at or before 0 becomes 1 ns
    // (long past, so the fd is readable at once).
    const int64_t t = std::max<int64_t>(deadline_ns, 1);
    itimerspec spec{};
    spec.it_value.tv_sec = static_cast<time_t>(t / kNsPerSecond);
    spec.it_value.tv_nsec = static_cast<long>(t % kNsPerSecond);
    // Setting the timer also clears any expiry not yet read.
    ::timerfd_settime(fd_.get(), TFD_TIMER_ABSTIME, &spec, nullptr);
  }

  void disarm() override {
    const itimerspec spec{};
    ::timerfd_settime(fd_.get(), 0, &spec, nullptr);
  }

  bool consume() override {
    uint64_t expirations = 0;
    return ::read(fd_.get(), &expirations, sizeof expirations) ==
           static_cast<ssize_t>(sizeof expirations);
  }

 private:
  UniqueFd fd_;
};

}  // namespace

// ---------------------------------------------------------------------------
// SteadyClock

int64_t SteadyClock::nowNs() const {
  return monotonicNs();
}

std::unique_ptr<Clock::Waiter> SteadyClock::createWaiter() {
  return std::make_unique<SteadyWaiter>();
}

Result<std::unique_ptr<Timer>> SteadyClock::createTimer() {
  const int fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (fd < 0) {
    return Error::device(std::string("timerfd_create: ") + std::strerror(errno));
  }
  return std::unique_ptr<Timer>(std::make_unique<SteadyTimer>(UniqueFd(fd)));
}

// ---------------------------------------------------------------------------
// SimulatedClock
//
// Bookkeeping, all under mutex_: a waiter is either busy (its thread runs;
// counted in busy_) or waiting (registered with a deadline). advanceTo()
// steps from deadline to deadline; at each step it marks the due waiters
// busy, wakes them, and waits until busy_ is back to zero.

class SimulatedClock::SimWaiter final : public Clock::Waiter {
 public:
  explicit SimWaiter(SimulatedClock& clock) : clock_(clock) {
    const std::lock_guard lock(clock_.mutex_);
    clock_.waiters_.insert(this);
    ++clock_.busy_;  // busy until its thread first waits
  }

  ~SimWaiter() override {
    const std::lock_guard lock(clock_.mutex_);
    if (!waiting_) {
      --clock_.busy_;
    }
    clock_.waiters_.erase(this);
    clock_.idle_cv_.notify_all();
  }

  SimWaiter(const SimWaiter&) = delete;
  SimWaiter& operator=(const SimWaiter&) = delete;

  bool sleepUntil(int64_t deadline_ns, const std::stop_token& stop) override {
    std::unique_lock lock(clock_.mutex_);
    if (stop.stop_requested()) {
      return false;
    }
    if (deadline_ns <= clock_.nowNs()) {
      return true;  // stays busy: its thread keeps running
    }
    deadline_ = deadline_ns;
    waiting_ = true;
    --clock_.busy_;
    clock_.idle_cv_.notify_all();
    // The advancer clears waiting_ (and counts us busy again) when it wakes us.
    const bool woken = clock_.wake_cv_.wait(lock, stop, [this] { return !waiting_; });
    if (!woken) {
      waiting_ = false;
      ++clock_.busy_;  // running again, towards its exit
      return false;
    }
    return true;
  }

  // Under clock_.mutex_.
  bool waiting() const { return waiting_; }
  int64_t deadline() const { return deadline_; }
  void wakeLocked() {
    waiting_ = false;
    ++clock_.busy_;
  }

 private:
  SimulatedClock& clock_;
  bool waiting_ = false;
  int64_t deadline_ = 0;
};

class SimulatedClock::SimTimer final : public Timer {
 public:
  SimTimer(SimulatedClock& clock, UniqueFd fd) : clock_(clock), fd_(std::move(fd)) {
    const std::lock_guard lock(clock_.mutex_);
    clock_.timers_.insert(this);
  }

  ~SimTimer() override {
    const std::lock_guard lock(clock_.mutex_);
    clock_.timers_.erase(this);
  }

  SimTimer(const SimTimer&) = delete;
  SimTimer& operator=(const SimTimer&) = delete;

  int fd() const override { return fd_.get(); }

  void arm(int64_t deadline_ns) override {
    const std::lock_guard lock(clock_.mutex_);
    drainEventFd(fd_.get());
    armed_ = false;
    if (deadline_ns <= clock_.nowNs()) {
      signalEventFd(fd_.get());
    } else {
      armed_ = true;
      deadline_ = deadline_ns;
    }
  }

  void disarm() override {
    const std::lock_guard lock(clock_.mutex_);
    armed_ = false;
    drainEventFd(fd_.get());
  }

  bool consume() override {
    const std::lock_guard lock(clock_.mutex_);
    return drainEventFd(fd_.get());
  }

  // Under clock_.mutex_.
  bool armed() const { return armed_; }
  int64_t deadline() const { return deadline_; }
  void fireLocked() {
    armed_ = false;
    signalEventFd(fd_.get());
  }

 private:
  SimulatedClock& clock_;
  UniqueFd fd_;
  bool armed_ = false;
  int64_t deadline_ = 0;
};

SimulatedClock::SimulatedClock(int64_t start_ns) : now_(start_ns) {}

SimulatedClock::~SimulatedClock() = default;

std::unique_ptr<Clock::Waiter> SimulatedClock::createWaiter() {
  return std::make_unique<SimWaiter>(*this);
}

Result<std::unique_ptr<Timer>> SimulatedClock::createTimer() {
  Result<UniqueFd> fd = makeEventFd();
  if (!fd) {
    return fd.error();
  }
  return std::unique_ptr<Timer>(std::make_unique<SimTimer>(*this, std::move(fd).value()));
}

std::optional<int64_t> SimulatedClock::nextDeadlineLocked() const {
  std::optional<int64_t> next;
  for (const SimWaiter* w : waiters_) {
    if (w->waiting() && (!next || w->deadline() < *next)) {
      next = w->deadline();
    }
  }
  for (const SimTimer* t : timers_) {
    if (t->armed() && (!next || t->deadline() < *next)) {
      next = t->deadline();
    }
  }
  return next;
}

std::optional<int64_t> SimulatedClock::nextDeadlineNs() const {
  const std::lock_guard lock(mutex_);
  return nextDeadlineLocked();
}

int SimulatedClock::waiterCount() const {
  const std::lock_guard lock(mutex_);
  return static_cast<int>(waiters_.size());
}

int SimulatedClock::waitingCount() const {
  const std::lock_guard lock(mutex_);
  return static_cast<int>(std::count_if(waiters_.begin(), waiters_.end(),
                                        [](const SimWaiter* w) { return w->waiting(); }));
}

void SimulatedClock::waitUntilIdleLocked(std::unique_lock<std::mutex>& lock) {
  // A safety net, not timing logic: a correct backend goes back to waiting
  // in microseconds.
  if (!idle_cv_.wait_for(lock, std::chrono::nanoseconds(kBusyLimitNs),
                         [this] { return busy_ == 0; })) {
    throw std::logic_error("SimulatedClock: at t=" + std::to_string(nowNs()) + " ns, " +
                           std::to_string(busy_) +
                           " woken thread(s) did not wait again; a backend thread is blocked "
                           "on something other than the clock");
  }
}

void SimulatedClock::advanceTo(int64_t t_ns) {
  const std::lock_guard serial(advance_mutex_);
  std::unique_lock lock(mutex_);
  if (t_ns < nowNs()) {
    throw std::invalid_argument("SimulatedClock::advanceTo: " + std::to_string(t_ns) +
                                " ns is before now (" + std::to_string(nowNs()) + " ns)");
  }
  for (;;) {
    waitUntilIdleLocked(lock);
    const std::optional<int64_t> next = nextDeadlineLocked();
    if (!next || *next > t_ns) {
      now_.store(t_ns, std::memory_order_release);
      return;
    }
    const int64_t step = std::max(*next, nowNs());
    now_.store(step, std::memory_order_release);
    bool woke = false;
    for (SimWaiter* w : waiters_) {
      if (w->waiting() && w->deadline() <= step) {
        w->wakeLocked();
        woke = true;
      }
    }
    for (SimTimer* t : timers_) {
      if (t->armed() && t->deadline() <= step) {
        t->fireLocked();
      }
    }
    if (woke) {
      wake_cv_.notify_all();
    }
  }
}

}  // namespace lenslet::hal

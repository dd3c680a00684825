#pragma once
// Time for the HAL. Every device, debouncer and watchdog reads time from an
// injected Clock, never from the system directly, so that a simulated run can
// be deterministic and timing tests need no sleeps.
//
// Three notions:
//  - nowNs(): monotonic nanoseconds. On SteadyClock this is CLOCK_MONOTONIC,
//    the clock of DRM flip and GPIO event timestamps.
//  - Clock::Waiter: how a backend thread paces itself ("sleep until t, or
//    until asked to stop"). One waiter per thread.
//  - Timer: a pollable deadline for the event loop (timerfd on SteadyClock).
//
// SimulatedClock is lockstep, in the manner of PX4's lockstep scheduler: time
// only moves when its owner calls advanceTo()/advanceBy(), and advanceTo()
// returns only once every thread it woke has gone back to waiting. A test
// that advances the clock therefore sees everything that "happened" by then,
// and a simulated run goes as fast as the machine allows.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <stop_token>

#include "hal/unique_fd.h"
#include "pipeline/core/result.h"

namespace lenslet::hal {

constexpr int64_t kNsPerMs = 1'000'000;
constexpr int64_t kNsPerSecond = 1'000'000'000;

// A pollable deadline on a Clock. Not thread-safe: one owner (normally the
// event loop) arms, disarms and consumes it.
class Timer {
 public:
  virtual ~Timer() = default;

  // Readable from the moment the clock reaches the armed deadline until
  // consume() or the next arm()/disarm().
  // Runs on: any thread (the fd is only read by the owner).
  virtual int fd() const = 0;

  // Arms (or re-arms) at an absolute time on the clock. A deadline at or
  // before now makes the fd readable at once.
  // Runs on: the owner's thread.
  virtual void arm(int64_t deadline_ns) = 0;

  // Runs on: the owner's thread.
  virtual void disarm() = 0;

  // Whether the deadline was reached since the last arm(); makes the fd
  // unreadable again.
  // Runs on: the owner's thread.
  virtual bool consume() = 0;
};

class Clock {
 public:
  // How one backend thread waits for a time. Create it on the thread that
  // starts the backend thread (before starting it), move it to that thread,
  // and destroy it when the thread is done. On a lockstep clock a waiter
  // counts as busy from creation until it waits, and again from the moment
  // it is woken until it waits again or is destroyed, and the clock does not
  // advance while any waiter is busy. A woken thread must therefore never
  // block on the clock's owner.
  class Waiter {
   public:
    virtual ~Waiter() = default;

    // Blocks until the clock reaches deadline_ns (returns true) or stop is
    // requested (returns false). Returns true at once if the deadline has
    // passed.
    // Runs on: the thread that owns this waiter.
    virtual bool sleepUntil(int64_t deadline_ns, const std::stop_token& stop) = 0;
  };

  virtual ~Clock() = default;

  // Monotonic time in nanoseconds.
  // Runs on: any thread.
  virtual int64_t nowNs() const = 0;

  // Runs on: any thread.
  virtual std::unique_ptr<Waiter> createWaiter() = 0;

  // Errors only when the system is out of fds. The clock must outlive it.
  // Runs on: any thread.
  virtual Result<std::unique_ptr<Timer>> createTimer() = 0;
};

// CLOCK_MONOTONIC; waits are real. Timers are timerfds.
class SteadyClock final : public Clock {
 public:
  int64_t nowNs() const override;
  std::unique_ptr<Waiter> createWaiter() override;
  Result<std::unique_ptr<Timer>> createTimer() override;
};

// Lockstep time (see the top of this file). Thread-safe. Starts at
// start_ns; time never goes backwards. The clock must outlive its waiters and
// timers.
class SimulatedClock final : public Clock {
 public:
  explicit SimulatedClock(int64_t start_ns = 0);
  ~SimulatedClock() override;

  SimulatedClock(const SimulatedClock&) = delete;
  SimulatedClock& operator=(const SimulatedClock&) = delete;

  int64_t nowNs() const override { return now_.load(std::memory_order_acquire); }
  std::unique_ptr<Waiter> createWaiter() override;
  Result<std::unique_ptr<Timer>> createTimer() override;

  // Moves time to t_ns through every waiter and timer deadline on the way,
  // in order: at each deadline d, nowNs() reads d, the waiters due wake and
  // run until they wait again (or are destroyed), timers due become
  // readable, and only then does time move on. So one big step behaves like
  // many small ones. Throws std::invalid_argument if t_ns is in the past, and
  // std::logic_error if a woken thread does not wait again within
  // kBusyLimit of real time (a backend that blocks on the clock's owner).
  // Runs on: the clock's owner (calls are serialised).
  void advanceTo(int64_t t_ns);
  void advanceBy(int64_t dt_ns) { advanceTo(nowNs() + dt_ns); }

  // The earliest deadline a waiter or an armed timer is waiting for; nullopt
  // if nothing waits. A simulated run can jump there: advanceTo(*next).
  // Runs on: any thread.
  std::optional<int64_t> nextDeadlineNs() const;

  // How many waiters exist, and how many of them are waiting (for tests).
  // Runs on: any thread.
  int waiterCount() const;
  int waitingCount() const;

  // Real time a woken thread may take before advanceTo() gives up on it.
  static constexpr int64_t kBusyLimitNs = 30 * kNsPerSecond;

 private:
  class SimWaiter;
  class SimTimer;
  friend class SimWaiter;
  friend class SimTimer;

  std::optional<int64_t> nextDeadlineLocked() const;
  void waitUntilIdleLocked(std::unique_lock<std::mutex>& lock);

  std::atomic<int64_t> now_;
  std::mutex advance_mutex_;             // serialises advanceTo()
  mutable std::mutex mutex_;             // everything below
  std::condition_variable_any wake_cv_;  // waiters wait on it
  std::condition_variable idle_cv_;      // advanceTo() waits on it for busy_ == 0
  std::set<SimWaiter*> waiters_;
  std::set<SimTimer*> timers_;
  int busy_ = 0;
};

}  // namespace lenslet::hal

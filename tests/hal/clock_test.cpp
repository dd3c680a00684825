#include <atomic>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <stop_token>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hal/clock.h"
#include "hal/unique_fd.h"

namespace lenslet::hal {
namespace {

// A thread that sleeps until each of `deadlines` in turn and records the
// clock's time every time it wakes.
class Sleeper {
 public:
  Sleeper(Clock& clock, std::vector<int64_t> deadlines) : clock_(clock) {
    std::unique_ptr<Clock::Waiter> waiter = clock.createWaiter();
    thread_ = std::jthread(
        [this, d = std::move(deadlines), w = std::move(waiter)](std::stop_token stop) mutable {
          for (const int64_t deadline : d) {
            if (!w->sleepUntil(deadline, stop)) {
              stopped_ = true;
              return;
            }
            const std::lock_guard lock(mutex_);
            woke_at_.push_back(clock_.nowNs());
          }
        });
  }

  std::vector<int64_t> wokeAt() {
    const std::lock_guard lock(mutex_);
    return woke_at_;
  }
  void stop() {
    thread_.request_stop();
    thread_.join();
  }
  bool stopped() const { return stopped_; }

 private:
  Clock& clock_;
  std::mutex mutex_;
  std::vector<int64_t> woke_at_;
  std::atomic<bool> stopped_{false};
  std::jthread thread_;
};

TEST(HalSimulatedClock, TimeMovesOnlyWhenAdvanced) {
  SimulatedClock clock(1000);
  EXPECT_EQ(clock.nowNs(), 1000);
  clock.advanceBy(5);
  EXPECT_EQ(clock.nowNs(), 1005);
  clock.advanceTo(2000);
  EXPECT_EQ(clock.nowNs(), 2000);
  EXPECT_THROW(clock.advanceTo(1999), std::invalid_argument);
  EXPECT_EQ(clock.nowNs(), 2000);
}

TEST(HalSimulatedClock, WaiterWakesExactlyAtItsDeadlineNotBefore) {
  SimulatedClock clock;
  Sleeper sleeper(clock, {100});
  clock.advanceTo(99);  // returns once the sleeper waits (lockstep)
  EXPECT_TRUE(sleeper.wokeAt().empty());
  EXPECT_EQ(clock.waitingCount(), 1);
  EXPECT_EQ(clock.nextDeadlineNs(), 100);
  clock.advanceTo(100);
  // advanceTo returned only after the woken thread finished its work.
  EXPECT_EQ(sleeper.wokeAt(), std::vector<int64_t>{100});
}

TEST(HalSimulatedClock, OneBigStepVisitsEveryDeadlineInOrder) {
  SimulatedClock clock;
  Sleeper sleeper(clock, {10, 20, 35, 35, 90});
  clock.advanceTo(1000);
  // Each wake saw its own deadline as "now", as if time had moved in small
  // steps; the repeated deadline returned at once.
  EXPECT_EQ(sleeper.wokeAt(), (std::vector<int64_t>{10, 20, 35, 35, 90}));
  EXPECT_EQ(clock.nowNs(), 1000);
  EXPECT_EQ(clock.waiterCount(), 0);  // the thread finished and dropped its waiter
}

TEST(HalSimulatedClock, ConcurrentWaitersEachWakeAtTheirOwnDeadline) {
  SimulatedClock clock;
  const std::vector<int64_t> deadlines = {50, 10, 80, 30, 30, 70, 20, 60};
  std::vector<std::unique_ptr<Sleeper>> sleepers;
  for (const int64_t d : deadlines) {
    sleepers.push_back(std::make_unique<Sleeper>(clock, std::vector<int64_t>{d}));
  }
  for (int64_t t = 0; t <= 90; t += 5) {
    clock.advanceTo(t);
    for (size_t i = 0; i < deadlines.size(); ++i) {
      const std::vector<int64_t> woke = sleepers[i]->wokeAt();
      if (deadlines[i] <= t) {
        EXPECT_EQ(woke, std::vector<int64_t>{deadlines[i]}) << "sleeper " << i << " at " << t;
      } else {
        EXPECT_TRUE(woke.empty()) << "sleeper " << i << " woke early at " << t;
      }
    }
  }
}

TEST(HalSimulatedClock, StopWakesAWaiterWithoutMovingTime) {
  SimulatedClock clock;
  Sleeper sleeper(clock, {1'000'000'000'000});
  clock.advanceTo(1);  // the sleeper is waiting now
  sleeper.stop();
  EXPECT_TRUE(sleeper.stopped());
  EXPECT_TRUE(sleeper.wokeAt().empty());
  EXPECT_EQ(clock.nowNs(), 1);
  EXPECT_EQ(clock.waiterCount(), 0);
}

TEST(HalSimulatedClock, PastDeadlineReturnsAtOnceAndStopWins) {
  SimulatedClock clock(500);
  std::unique_ptr<Clock::Waiter> waiter = clock.createWaiter();
  std::stop_source source;
  EXPECT_TRUE(waiter->sleepUntil(500, source.get_token()));
  EXPECT_TRUE(waiter->sleepUntil(10, source.get_token()));
  source.request_stop();
  EXPECT_FALSE(waiter->sleepUntil(10, source.get_token()));
}

TEST(HalSimulatedClock, TimerIsReadableFromItsDeadline) {
  SimulatedClock clock;
  Result<std::unique_ptr<Timer>> made = clock.createTimer();
  ASSERT_TRUE(made.ok()) << made.error().message;
  Timer& timer = **made;
  timer.arm(50);
  EXPECT_EQ(clock.nextDeadlineNs(), 50);
  clock.advanceTo(49);
  EXPECT_FALSE(isReadable(timer.fd()));
  EXPECT_FALSE(timer.consume());
  clock.advanceTo(50);
  EXPECT_TRUE(isReadable(timer.fd()));
  EXPECT_TRUE(timer.consume());
  EXPECT_FALSE(isReadable(timer.fd()));
  EXPECT_FALSE(clock.nextDeadlineNs().has_value());

  timer.arm(10);  // in the past: readable at once
  EXPECT_TRUE(isReadable(timer.fd()));
  timer.arm(100);  // re-arming clears it
  EXPECT_FALSE(isReadable(timer.fd()));
  timer.disarm();
  clock.advanceTo(200);
  EXPECT_FALSE(isReadable(timer.fd()));
}

TEST(HalSimulatedClock, TimerDeadlinesAreStepsToo) {
  SimulatedClock clock;
  Result<std::unique_ptr<Timer>> made = clock.createTimer();
  ASSERT_TRUE(made.ok());
  (*made)->arm(40);
  Sleeper sleeper(clock, {30, 60});
  clock.advanceTo(100);
  EXPECT_EQ(sleeper.wokeAt(), (std::vector<int64_t>{30, 60}));
  EXPECT_TRUE((*made)->consume());
}

TEST(HalSteadyClock, IsMonotonicAndItsTimerAndWaiterWork) {
  SteadyClock clock;
  const int64_t a = clock.nowNs();
  const int64_t b = clock.nowNs();
  EXPECT_GT(a, 0);
  EXPECT_GE(b, a);

  Result<std::unique_ptr<Timer>> made = clock.createTimer();
  ASSERT_TRUE(made.ok()) << made.error().message;
  Timer& timer = **made;
  timer.arm(clock.nowNs() + 3600 * kNsPerSecond);
  EXPECT_FALSE(isReadable(timer.fd()));
  timer.arm(clock.nowNs() - 1);  // already due
  EXPECT_TRUE(isReadable(timer.fd()));
  EXPECT_TRUE(timer.consume());
  EXPECT_FALSE(isReadable(timer.fd()));
  timer.arm(0);
  EXPECT_TRUE(isReadable(timer.fd()));
  timer.disarm();
  EXPECT_FALSE(isReadable(timer.fd()));

  std::unique_ptr<Clock::Waiter> waiter = clock.createWaiter();
  std::stop_source source;
  EXPECT_TRUE(waiter->sleepUntil(clock.nowNs() - 1, source.get_token()));
  source.request_stop();
  EXPECT_FALSE(waiter->sleepUntil(clock.nowNs() + 3600 * kNsPerSecond, source.get_token()));
}

TEST(HalSteadyClock, StopInterruptsALongWait) {
  SteadyClock clock;
  std::atomic<int> result{-1};
  std::unique_ptr<Clock::Waiter> waiter = clock.createWaiter();
  std::jthread thread([&](std::stop_token stop) {
    result = waiter->sleepUntil(clock.nowNs() + 3600 * kNsPerSecond, stop) ? 1 : 0;
  });
  thread.request_stop();
  thread.join();
  EXPECT_EQ(result.load(), 0);
}

TEST(HalUniqueFd, OwnsReleasesAndSignals) {
  Result<UniqueFd> made = makeEventFd();
  ASSERT_TRUE(made.ok());
  UniqueFd fd = std::move(made).value();
  ASSERT_TRUE(fd.isValid());
  EXPECT_FALSE(isReadable(fd.get()));
  signalEventFd(fd.get());
  signalEventFd(fd.get());
  EXPECT_TRUE(isReadable(fd.get()));
  EXPECT_TRUE(drainEventFd(fd.get()));
  EXPECT_FALSE(isReadable(fd.get()));
  EXPECT_FALSE(drainEventFd(fd.get()));

  UniqueFd moved = std::move(fd);
  EXPECT_FALSE(fd.isValid());  // NOLINT(bugprone-use-after-move): checking the moved-from state
  const int raw = moved.release();
  EXPECT_FALSE(moved.isValid());
  UniqueFd again(raw);  // takes it back, closes it at scope end
  EXPECT_EQ(again.get(), raw);
}

}  // namespace
}  // namespace lenslet::hal

#include "hal/debouncer.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace lenslet::hal {

Debouncer::Debouncer(DebounceConfig config, bool pressed)
    : config_(config), stable_(pressed), raw_(pressed) {
  if (config_.settle_ns <= 0 || config_.long_press_ns <= config_.settle_ns) {
    throw std::invalid_argument("Debouncer: need 0 < settle_ns (" +
                                std::to_string(config_.settle_ns) + ") < long_press_ns (" +
                                std::to_string(config_.long_press_ns) + ")");
  }
  // A button already held when we start has no press time: no LongPress.
  long_press_done_ = pressed;
}

std::optional<int64_t> Debouncer::longPressDue() const {
  if (!stable_ || long_press_done_ || !pressed_since_) {
    return std::nullopt;
  }
  const int64_t due = *pressed_since_ + config_.long_press_ns;
  if (burst_start_ && *burst_start_ < due) {
    return std::nullopt;  // a burst began before the threshold: wait for its verdict
  }
  return due;
}

void Debouncer::advance(int64_t now_ns) {
  if (now_ns < now_) {
    return;
  }
  now_ = now_ns;
  for (;;) {
    const std::optional<int64_t> long_due = longPressDue();
    const std::optional<int64_t> settle_due =
        burst_start_ ? std::optional<int64_t>(last_edge_ + config_.settle_ns) : std::nullopt;
    if (long_due && *long_due <= now_ && (!settle_due || *long_due <= *settle_due)) {
      emit(ButtonAction::LongPress, *long_due);
      long_press_done_ = true;
      continue;
    }
    if (settle_due && *settle_due <= now_) {
      if (raw_ != stable_) {
        stable_ = raw_;
        if (stable_) {
          emit(ButtonAction::Press, *burst_start_);
          pressed_since_ = *burst_start_;
          long_press_done_ = false;
        } else {
          emit(ButtonAction::Release, *burst_start_);
          pressed_since_.reset();
        }
      }
      burst_start_.reset();
      continue;
    }
    return;
  }
}

void Debouncer::edge(int64_t t_ns, bool pressed) {
  const int64_t t = std::max(t_ns, now_);
  advance(t);
  raw_ = pressed;
  last_edge_ = t;
  if (!burst_start_) {
    burst_start_ = t;
  }
}

std::vector<DebounceEvent> Debouncer::takeEvents() {
  return std::exchange(events_, {});
}

std::optional<int64_t> Debouncer::nextDeadline() const {
  std::optional<int64_t> next = longPressDue();
  if (burst_start_) {
    const int64_t settle_due = last_edge_ + config_.settle_ns;
    if (!next || settle_due < *next) {
      next = settle_due;
    }
  }
  return next;
}

}  // namespace lenslet::hal

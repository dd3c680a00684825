#pragma once
// RAII ownership of file descriptors, and the eventfd helpers that the HAL's
// pollable "something is waiting" flags are made of.
//
// Every fd the HAL opens is held by a UniqueFd. It closes on destruction;
// release() hands the fd over and must not be ignored.

#include <utility>

#include "pipeline/core/result.h"

namespace lenslet::hal {

class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { reset(); }

  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept {
    if (this != &other) {
      reset(other.release());
    }
    return *this;
  }

  int get() const { return fd_; }
  bool isValid() const { return fd_ >= 0; }

  // Gives up ownership: the caller must close the returned fd.
  [[nodiscard]] int release() { return std::exchange(fd_, -1); }

  // Closes the held fd (if any) and takes `fd`.
  void reset(int fd = -1);

 private:
  int fd_ = -1;
};

// A non-blocking, close-on-exec eventfd with a zero counter.
// Runs on: any thread.
Result<UniqueFd> makeEventFd();

// Makes an eventfd readable (adds 1 to its counter). Safe from any thread.
// Runs on: any thread.
void signalEventFd(int fd);

// Makes an eventfd unreadable again; returns whether it was readable.
// Runs on: any thread.
bool drainEventFd(int fd);

// Whether `fd` is readable right now (poll with a zero timeout). For tests
// and assertions; an event loop polls all of its fds at once instead.
// Runs on: any thread.
bool isReadable(int fd);

}  // namespace lenslet::hal

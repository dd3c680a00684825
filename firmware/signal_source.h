#pragma once
// SIGTERM, SIGINT and SIGHUP as a pollable fd (signalfd), so that the event
// loop handles them like any other event and no handler runs at an
// arbitrary point. The signals are blocked in the calling thread; create
// this before starting any thread, so that every thread inherits the mask.

#include <optional>

#include "hal/unique_fd.h"

namespace lenslet::firmware {

enum class ServiceSignal { Terminate, Reload };

class SignalSource {
 public:
  // Throws std::runtime_error if the mask or the signalfd cannot be set up
  // (a start-up failure).
  SignalSource();
  ~SignalSource();

  SignalSource(const SignalSource&) = delete;
  SignalSource& operator=(const SignalSource&) = delete;

  int fd() const { return fd_.get(); }

  // The next pending signal without blocking; nullopt if none.
  std::optional<ServiceSignal> take();

 private:
  hal::UniqueFd fd_;
};

}  // namespace lenslet::firmware

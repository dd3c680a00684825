#pragma once
// The event loop's timers come from the injected Clock (timerfds on a real
// one, lockstep deadlines on a simulated one).

#include <memory>

#include "hal/clock.h"

namespace lenslet::firmware {

// A timer on `clock`; throws std::runtime_error naming `what` if none can be
// made (out of fds: a start-up failure).
std::unique_ptr<hal::Timer> makeTimer(hal::Clock& clock, const char* what);

}  // namespace lenslet::firmware

#pragma once
// Registers the simulated backends: camera "sim", display "sim", buttons
// "sim", and the frame generator "plane". Call it once at start-up before
// creating backends by name (later calls do nothing). Registration is
// explicit rather than by static objects, which a static library would drop
// (see hal/backend_registry.h).

namespace lenslet::sim {

// Runs on: any thread (thread-safe, idempotent).
void registerSimBackends();

}  // namespace lenslet::sim

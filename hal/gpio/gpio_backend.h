#pragma once
// Registers the GPIO family's backends: buttons "gpiod" (GpioButtons over
// libgpiod 1.6; settings in gpio_buttons.h). Call it once at start-up before
// creating backends by name; later calls do nothing.

namespace lenslet::hal::gpio {

// Runs on: any thread (thread-safe, idempotent).
void registerGpiodBackend();

}  // namespace lenslet::hal::gpio

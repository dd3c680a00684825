#include "hal/gpio/gpio_backend.h"

#include <mutex>

#include "hal/backend_registry.h"
#include "hal/gpio/gpio_buttons.h"

namespace lenslet::hal::gpio {

void registerGpiodBackend() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerButtonBackend("gpiod",
                          [](const BackendContext& ctx) { return GpioButtons::create(ctx); });
  });
}

}  // namespace lenslet::hal::gpio

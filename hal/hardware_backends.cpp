#include "hal/hardware_backends.h"

#include <mutex>

namespace lenslet::hal {

void registerHardwareBackends() {
  static std::once_flag once;
  std::call_once(once, [] {
    // Each family registers its factories (and camera probes) here.
  });
}

}  // namespace lenslet::hal

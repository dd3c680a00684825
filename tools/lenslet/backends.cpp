#include "tools/lenslet/backends.h"

#include "hal/hardware_backends.h"
#include "sim/hal/sim_backends.h"

namespace lenslet::tool {

void registerToolBackends() {
  sim::registerSimBackends();
  hal::registerHardwareBackends();
}

}  // namespace lenslet::tool

#include "tools/lenslet/backends.h"

#include "hal/replay/replay_backend.h"
#include "sim/hal/sim_backends.h"

namespace lenslet::tool {

void registerToolBackends() {
  sim::registerSimBackends();
  hal::replay::registerReplayBackend();
}

}  // namespace lenslet::tool

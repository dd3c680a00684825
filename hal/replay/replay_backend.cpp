#include "hal/replay/replay_backend.h"

#include <mutex>
#include <vector>

#include "hal/backend_registry.h"
#include "hal/replay/replay_camera.h"

namespace lenslet::hal::replay {

void registerReplayBackend() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerCameraBackend("replay", &ReplayCamera::create);
    registerCameraProbe("replay", [] { return std::vector<CameraInfo>{}; });
  });
}

}  // namespace lenslet::hal::replay

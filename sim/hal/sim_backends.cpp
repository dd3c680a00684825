#include "sim/hal/sim_backends.h"

#include <mutex>

#include "hal/backend_registry.h"
#include "sim/hal/frame_generator.h"
#include "sim/hal/kinect2_generator.h"
#include "sim/hal/plane_generator.h"
#include "sim/hal/sim_buttons.h"
#include "sim/hal/sim_camera.h"
#include "sim/hal/sim_display.h"

namespace lenslet::sim {

void registerSimBackends() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerFrameGenerator("plane", &PlaneFrameGenerator::create);
    registerFrameGenerator("kinect2", &Kinect2FrameGenerator::create);
    hal::registerCameraBackend("sim", &SimCamera::create);
    hal::registerDisplayBackend("sim", &SimDisplay::create);
    hal::registerButtonBackend("sim", &SimButtons::create);
  });
}

}  // namespace lenslet::sim

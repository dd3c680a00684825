#include "hal/hardware_backends.h"

#include <mutex>

#include "hal/gpio/gpio_backend.h"
#include "hal/kinect1/kinect1_backend.h"
#include "hal/kinect2/kinect2_camera.h"
#include "hal/kms/kms_backend.h"
#include "hal/replay/replay_backend.h"
#include "hal/v4l2/v4l2_backend.h"

namespace lenslet::hal {

void registerHardwareBackends() {
  static std::once_flag once;
  std::call_once(once, [] {
    // Each family registers its factories (and camera probes) here.
    gpio::registerGpiodBackend();
    kinect2::registerKinect2Backend();
    kms::registerKmsBackend();
    replay::registerReplayBackend();
    kinect1::registerKinect1Backend();
    v4l2::registerV4l2Backend();
  });
}

}  // namespace lenslet::hal

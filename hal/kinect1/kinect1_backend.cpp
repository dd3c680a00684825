#include "hal/kinect1/kinect1_backend.h"

#include <mutex>
#include <string>

#include <dlfcn.h>
#include <libfreenect.h>

#include "hal/kinect1/kinect1_camera.h"

namespace lenslet::hal::kinect1 {
namespace {

using ListAttributes = int (*)(freenect_context*, freenect_device_attributes**);
using FreeAttributes = void (*)(freenect_device_attributes*);

// fakenect 0.5 (the replay library) lacks the attribute calls; looked up at
// run time so that a program linked with this backend still loads under it.
template <typename F>
F lookUp(const char* symbol) {
  return reinterpret_cast<F>(::dlsym(RTLD_DEFAULT, symbol));
}

}  // namespace

std::vector<CameraInfo> probeKinect1Devices() {
  std::vector<CameraInfo> out;
  freenect_context* ctx = nullptr;
  if (freenect_init(&ctx, nullptr) < 0) {
    CameraInfo info{"kinect1", "Kinect v1", "", "", {}, "freenect_init failed (no USB access?)"};
    out.push_back(std::move(info));
    return out;
  }
  freenect_set_log_level(ctx, FREENECT_LOG_FATAL);
  freenect_select_subdevices(ctx, FREENECT_DEVICE_CAMERA);
  const int count = freenect_num_devices(ctx);
  std::vector<std::string> serials;
  const auto list = lookUp<ListAttributes>("freenect_list_device_attributes");
  const auto release = lookUp<FreeAttributes>("freenect_free_device_attributes");
  freenect_device_attributes* attributes = nullptr;
  if (list != nullptr && release != nullptr && list(ctx, &attributes) >= 0) {
    for (freenect_device_attributes* a = attributes; a != nullptr; a = a->next) {
      serials.emplace_back(a->camera_serial != nullptr ? a->camera_serial : "");
    }
    release(attributes);
  }
  for (int i = 0; i < count; ++i) {
    CameraInfo info;
    info.backend = "kinect1";
    info.kind = "Kinect v1";
    info.id = "index " + std::to_string(i);
    if (static_cast<size_t>(i) < serials.size() && !serials[static_cast<size_t>(i)].empty()) {
      info.id += ", serial " + serials[static_cast<size_t>(i)];
    }
    info.modes = {"depth 640x480@30 registered mm", "colour 640x480@30 RGB"};
    out.push_back(std::move(info));
  }
  freenect_shutdown(ctx);
  return out;
}

void registerKinect1Backend() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerCameraBackend("kinect1", &Kinect1Camera::create);
    registerCameraProbe("kinect1", &probeKinect1Devices);
  });
}

}  // namespace lenslet::hal::kinect1

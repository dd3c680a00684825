#include "hal/kms/kms_backend.h"

#include <mutex>

#include "hal/backend_registry.h"
#include "hal/kms/kms_display.h"
#include "hal/kms/libdrm_device.h"

namespace lenslet::hal::kms {

void registerKmsBackend() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerDisplayBackend("kms", [](const BackendContext& ctx) {
      return KmsDisplay::create(ctx, LibdrmDevice::cards());
    });
  });
}

}  // namespace lenslet::hal::kms

#include "hal/kms/drm_device.h"

#include <cmath>

namespace lenslet::hal::kms {

double DrmModeInfo::refreshHz() const {
  if (clock_khz == 0 || htotal == 0 || vtotal == 0) {
    return vrefresh;
  }
  // Rounded to 1/100 Hz so that 59.94 reads as 59.94, not 59.9401.
  const double hz = clock_khz * 1000.0 / (static_cast<double>(htotal) * vtotal);
  return std::round(hz * 100.0) / 100.0;
}

}  // namespace lenslet::hal::kms

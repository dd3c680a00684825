#pragma once
// The unit's devices, made by name through the HAL registry from the
// configuration's [camera], [display] and [buttons] tables. The service never
// names a concrete backend.

#include <memory>

#include "config/unit_config.h"
#include "hal/buttons.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/display.h"
#include "pipeline/core/result.h"

namespace lenslet::firmware {

struct Devices {
  std::unique_ptr<hal::DepthCamera> camera;
  std::unique_ptr<hal::Display> display;
  std::unique_ptr<hal::ButtonInput> buttons;  // null: backend "none"
};

// A backend table for a backend that does not exist ([camera.kinnect2]) is
// an error too, so a misspelt table never goes unnoticed. Errors say which
// device failed: "camera: ...".
Result<Devices> createDevices(const UnitConfig& config, hal::Clock& clock);

}  // namespace lenslet::firmware

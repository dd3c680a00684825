#pragma once
// Registers the "kinect1" camera backend (Kinect1Camera, settings in
// kinect1_camera.h) and its probe: every Kinect v1 libfreenect sees, by
// index, with its camera serial where the library can list it.
//
// Example (config/lenslet.toml):
//   [camera]
//   backend = "kinect1"
//   [camera.kinect1]
//   index = 0
//   camera_file = "cameras/tum-fr3-office.toml"   # optional

#include <vector>

#include "hal/backend_registry.h"

namespace lenslet::hal::kinect1 {

// Idempotent.
// Runs on: any thread (start-up).
void registerKinect1Backend();

std::vector<CameraInfo> probeKinect1Devices();

}  // namespace lenslet::hal::kinect1

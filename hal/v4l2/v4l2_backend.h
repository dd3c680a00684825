#pragma once
// Registers the "v4l2" camera backend (V4l2Camera, settings in
// v4l2_camera.h) and its probe, which lists the /dev/video* capture nodes
// with their driver, card and the depth (Z16, Y16) and colour (YUYV, MJPG,
// RGB3) formats they offer, e.g.
//   v4l2  /dev/video0  V4L2 depth node (uvcvideo, Intel(R) RealSense(TM) Depth Camera 435)
//         depth Z16 640x480, 1280x720
// A node that cannot be opened or queried is listed with the problem.
//
// Example ([camera] in config/lenslet.toml):
//   [camera]
//   backend = "v4l2"
//   [camera.v4l2]
//   depth_device = "/dev/video0"
//   color_device = "/dev/video2"
//   camera_file = "cameras/realsense-d435.toml"

#include <string>
#include <vector>

#include "hal/backend_registry.h"
#include "hal/v4l2/v4l2_device.h"

namespace lenslet::hal::v4l2 {

// Idempotent.
// Runs on: any thread (start-up).
void registerV4l2Backend();

// What the probe says about one node (the probe's building block, testable
// with a fake device).
CameraInfo describeNode(V4l2Device& device);

// The probe: every /dev/video* capture node, sorted by path.
std::vector<CameraInfo> probeV4l2Nodes();

}  // namespace lenslet::hal::v4l2

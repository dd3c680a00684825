#pragma once
// What the status panel says, as a pure function of the service's state at
// one moment (a StatusSnapshot), so that the wording can be tested without a
// service, a panel or a clock. StatusPanel draws the lines.

#include <cstddef>
#include <cstdint>
#include <string>

#include "config/unit_config.h"
#include "firmware/status_panel.h"
#include "hal/depth_camera.h"

namespace lenslet::firmware {

struct StatusSnapshot {
  int preset_index = 0;  // 0-based; shown 1-based
  size_t preset_count = 0;
  std::string preset_name;
  double preset_depth_mm = 0;
  ModelMethod method = ModelMethod::Polygon;
  bool frozen = false;
  double fps = 0;  // presented frames per second over the last status interval
  hal::CameraState camera_state = hal::CameraState::Stopped;
  std::string camera_reason;  // why it stalled or went away; empty otherwise
  int64_t retry_in_ns = 0;    // Disconnected: time to the next start; <= 0 while it is due
  // Each empty or "<device>: what is wrong".
  std::string display_fault;
  std::string render_fault;
  std::string buttons_fault;
};

// The status panel's lines: title, preset, method, frame rate, camera, then
// one line per fault. Fault lines, and the camera line while the camera is
// stalled or disconnected, are marked to be drawn in the warning colour.
StatusLines statusText(const StatusSnapshot& snapshot);

// "43 mm": a depth as the status text and the log write it.
std::string formatDepth(double mm);

}  // namespace lenslet::firmware

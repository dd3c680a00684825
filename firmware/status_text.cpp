#include "firmware/status_text.h"

#include <fmt/format.h>

#include "firmware/unit_controls.h"

namespace lenslet::firmware {

std::string formatDepth(double mm) {
  return fmt::format("{:g} mm", mm);
}

StatusLines statusText(const StatusSnapshot& s) {
  StatusLines lines;
  lines.push_back({"Lenslet", false});
  lines.push_back({fmt::format("Preset {}/{}: {} - {}", s.preset_index + 1, s.preset_count,
                               s.preset_name, formatDepth(s.preset_depth_mm)),
                   false});
  lines.push_back(
      {std::string("Method: ") + methodName(s.method) + (s.frozen ? " (frozen)" : ""), false});
  lines.push_back({fmt::format("Frame rate: {:.1f} fps", s.fps), false});
  std::string camera = std::string("Camera: ") + hal::toString(s.camera_state);
  const bool camera_fault = s.camera_state == hal::CameraState::Stalled ||
                            s.camera_state == hal::CameraState::Disconnected;
  if (camera_fault && !s.camera_reason.empty()) {
    camera += " - " + s.camera_reason;
  }
  if (s.camera_state == hal::CameraState::Disconnected) {
    camera += s.retry_in_ns > 0
                  ? fmt::format(", retry in {:.1f} s", static_cast<double>(s.retry_in_ns) / 1e9)
                  : std::string(", retrying");
  }
  lines.push_back({camera, camera_fault});
  for (const std::string* fault : {&s.display_fault, &s.render_fault, &s.buttons_fault}) {
    if (!fault->empty()) {
      lines.push_back({"Fault: " + *fault, true});
    }
  }
  return lines;
}

}  // namespace lenslet::firmware

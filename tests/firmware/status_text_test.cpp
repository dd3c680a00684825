// What the status panel says for given moments of the service: the preset
// (1-based, of how many), the method and freeze, the frame rate, the camera
// with its reason and retry countdown while it is away, and one line per
// fault, with the fault lines marked.

#include "firmware/status_text.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/clock.h"

namespace lenslet::firmware {
namespace {

StatusSnapshot streaming() {
  StatusSnapshot s;
  s.preset_index = 1;
  s.preset_count = 3;
  s.preset_name = "middle";
  s.preset_depth_mm = 43.0;
  s.method = ModelMethod::Polygon;
  s.fps = 29.96;
  s.camera_state = hal::CameraState::Streaming;
  return s;
}

std::vector<std::string> texts(const StatusLines& lines) {
  std::vector<std::string> out;
  for (const StatusLine& l : lines) {
    out.push_back(l.text);
  }
  return out;
}

std::vector<bool> faults(const StatusLines& lines) {
  std::vector<bool> out;
  for (const StatusLine& l : lines) {
    out.push_back(l.fault);
  }
  return out;
}

TEST(FirmwareStatusText, AStreamingUnit) {
  const StatusLines lines = statusText(streaming());
  EXPECT_EQ(texts(lines),
            (std::vector<std::string>{"Lenslet", "Preset 2/3: middle - 43 mm", "Method: polygon",
                                      "Frame rate: 30.0 fps", "Camera: streaming"}));
  EXPECT_EQ(faults(lines), (std::vector<bool>{false, false, false, false, false}));
}

TEST(FirmwareStatusText, MethodAndFreeze) {
  StatusSnapshot s = streaming();
  s.preset_index = 0;
  s.preset_name = "near";
  s.preset_depth_mm = 32.5;
  s.method = ModelMethod::Points;
  s.frozen = true;
  const auto lines = texts(statusText(s));
  EXPECT_EQ(lines[1], "Preset 1/3: near - 32.5 mm");
  EXPECT_EQ(lines[2], "Method: point cloud (frozen)");
  s.method = ModelMethod::PolygonEdge;
  s.frozen = false;
  EXPECT_EQ(texts(statusText(s))[2], "Method: polygon-edge");
}

TEST(FirmwareStatusText, AStalledCameraWithItsReason) {
  StatusSnapshot s = streaming();
  s.camera_state = hal::CameraState::Stalled;
  s.camera_reason = "no frame for 300 ms";
  s.fps = 0;
  const StatusLines lines = statusText(s);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[3].text, "Frame rate: 0.0 fps");
  EXPECT_EQ(lines[4].text, "Camera: stalled - no frame for 300 ms");
  EXPECT_TRUE(lines[4].fault);
}

TEST(FirmwareStatusText, ADisconnectedCameraCountsDownToItsRetry) {
  StatusSnapshot s = streaming();
  s.camera_state = hal::CameraState::Disconnected;
  s.camera_reason = "disconnected: USB transfer failed";
  s.retry_in_ns = 2340 * hal::kNsPerMs;
  StatusLines lines = statusText(s);
  EXPECT_EQ(lines[4].text,
            "Camera: disconnected - disconnected: USB transfer failed, retry in 2.3 s");
  EXPECT_TRUE(lines[4].fault);
  s.retry_in_ns = 0;  // due: the restart is under way
  lines = statusText(s);
  EXPECT_EQ(lines[4].text, "Camera: disconnected - disconnected: USB transfer failed, retrying");
  s.camera_reason.clear();
  s.retry_in_ns = -5;
  EXPECT_EQ(statusText(s)[4].text, "Camera: disconnected, retrying");
}

TEST(FirmwareStatusText, AReasonShowsOnlyWhileTheCameraIsAway) {
  StatusSnapshot s = streaming();
  s.camera_state = hal::CameraState::Starting;
  s.camera_reason = "left over";
  s.retry_in_ns = 1000 * hal::kNsPerMs;
  const StatusLines lines = statusText(s);
  EXPECT_EQ(lines[4].text, "Camera: starting");
  EXPECT_FALSE(lines[4].fault);
}

TEST(FirmwareStatusText, OneMarkedLinePerFaultInDeviceOrder) {
  StatusSnapshot s = streaming();
  s.buttons_fault = "buttons: no such chip";
  s.display_fault = "display: unplugged";
  s.render_fault = "render: out of memory";
  const StatusLines lines = statusText(s);
  ASSERT_EQ(lines.size(), 8u);
  EXPECT_EQ(lines[5].text, "Fault: display: unplugged");
  EXPECT_EQ(lines[6].text, "Fault: render: out of memory");
  EXPECT_EQ(lines[7].text, "Fault: buttons: no such chip");
  EXPECT_EQ(faults(lines),
            (std::vector<bool>{false, false, false, false, false, true, true, true}));
  s.display_fault.clear();
  s.buttons_fault.clear();
  EXPECT_EQ(texts(statusText(s)).back(), "Fault: render: out of memory");
  EXPECT_EQ(statusText(s).size(), 6u);
}

}  // namespace
}  // namespace lenslet::firmware

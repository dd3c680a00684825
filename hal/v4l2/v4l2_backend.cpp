#include "hal/v4l2/v4l2_backend.h"

#include <algorithm>
#include <filesystem>
#include <mutex>
#include <system_error>

#include "hal/v4l2/linux_v4l2_device.h"
#include "hal/v4l2/v4l2_camera.h"
#include "hal/v4l2/v4l2_pixels.h"

namespace lenslet::hal::v4l2 {
namespace {

std::string sizesText(V4l2Device& device, uint32_t pixelformat) {
  Result<std::vector<FrameSizeRange>> sizes = device.frameSizes(pixelformat);
  std::string text;
  if (!sizes) {
    return text;
  }
  for (const FrameSizeRange& r : *sizes) {
    text += text.empty() ? " " : ", ";
    text += std::to_string(r.min_width) + "x" + std::to_string(r.min_height);
    if (r.min_width != r.max_width || r.min_height != r.max_height) {
      text += " .. " + std::to_string(r.max_width) + "x" + std::to_string(r.max_height);
    }
  }
  return text;
}

}  // namespace

CameraInfo describeNode(V4l2Device& device) {
  CameraInfo info;
  info.backend = "v4l2";
  info.kind = "V4L2 node";
  info.id = device.path();
  if (Status opened = device.open(); !opened) {
    info.problem = opened.error().message;
    return info;
  }
  Result<DeviceCaps> caps = device.queryCapabilities();
  Result<std::vector<FormatDesc>> formats =
      caps ? device.formats() : Result<std::vector<FormatDesc>>(caps.error());
  if (!caps || !formats) {
    info.problem = caps ? formats.error().message : caps.error().message;
    device.close();
    return info;
  }
  bool depth = false;
  bool color = false;
  for (const FormatDesc& f : *formats) {
    const uint32_t p = f.pixelformat;
    const bool is_depth = p == kPixZ16 || p == kPixY16;
    const bool is_color = p == kPixYuyv || p == kPixMjpeg || p == kPixRgb24;
    if (is_depth || is_color) {
      info.modes.push_back(std::string(is_depth ? "depth " : "colour ") + fourccName(p) +
                           sizesText(device, p));
    }
    depth = depth || is_depth;
    color = color || is_color;
  }
  device.close();
  info.kind = std::string("V4L2 ") +
              (depth && color ? "depth+colour"
               : depth        ? "depth"
               : color        ? "colour"
                              : "capture") +
              " node (" + caps->driver + ", " + caps->card + ")";
  if (!caps->video_capture || !caps->streaming) {
    info.problem = "not a streaming video capture node";
  } else if (!depth && !color) {
    info.problem = "offers no depth (Z16, Y16) or colour (YUYV, MJPG, RGB3) format";
  }
  return info;
}

std::vector<CameraInfo> probeV4l2Nodes() {
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("video", 0) == 0) {
      paths.push_back(entry.path().string());
    }
  }
  std::sort(paths.begin(), paths.end());
  std::vector<CameraInfo> out;
  for (const std::string& path : paths) {
    LinuxV4l2Device device(path);
    CameraInfo info = describeNode(device);
    // uvcvideo's metadata nodes are not cameras: leave them out.
    if (info.problem == "not a streaming video capture node") {
      continue;
    }
    out.push_back(std::move(info));
  }
  return out;
}

void registerV4l2Backend() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerCameraBackend("v4l2", &V4l2Camera::create);
    registerCameraProbe("v4l2", &probeV4l2Nodes);
  });
}

}  // namespace lenslet::hal::v4l2

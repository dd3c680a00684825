#pragma once
// Choosing a node's format: the node must be a streaming capture node that
// offers the wanted fourcc at the wanted size, and the driver must accept it
// as asked. Otherwise an Error that lists what the node does offer, so that
// the settings can be fixed from the message alone:
//   "/dev/video0: depth format Z16 is not offered; the node offers YUYV (YUYV 4:2:2), MJPG
//   (Motion-JPEG)"

#include <cstdint>
#include <string>

#include "hal/v4l2/v4l2_device.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::v4l2 {

struct FormatRequest {
  std::string role;  // "depth" or "colour", for messages
  uint32_t pixelformat = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  double fps = 30.0;
};

// The device must be open. Sets the format and frame rate; returns the
// format the driver set (with its bytesperline and sizeimage) and the frame
// rate it granted (nullopt for a node that sets none: not an error).
Result<PixFormat> negotiateFormat(V4l2Device& device, const FormatRequest& request);

}  // namespace lenslet::hal::v4l2

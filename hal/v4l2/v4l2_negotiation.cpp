#include "hal/v4l2/v4l2_negotiation.h"

#include <algorithm>
#include <vector>

namespace lenslet::hal::v4l2 {
namespace {

std::string sizeText(uint32_t width, uint32_t height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

std::string rangeText(const FrameSizeRange& r) {
  if (r.min_width == r.max_width && r.min_height == r.max_height) {
    return sizeText(r.min_width, r.min_height);
  }
  return sizeText(r.min_width, r.min_height) + " .. " + sizeText(r.max_width, r.max_height);
}

}  // namespace

Result<PixFormat> negotiateFormat(V4l2Device& device, const FormatRequest& request) {
  const std::string& node = device.path();
  const std::string wanted = fourccName(request.pixelformat);
  Result<DeviceCaps> caps = device.queryCapabilities();
  if (!caps) {
    return caps.error();
  }
  if (!caps->video_capture || !caps->streaming) {
    return Error::device(node + ": not a streaming video capture node (driver " + caps->driver +
                         ", card '" + caps->card + "'), cannot be the " + request.role + " node");
  }
  Result<std::vector<FormatDesc>> offered = device.formats();
  if (!offered) {
    return offered.error();
  }
  const bool has = std::any_of(offered->begin(), offered->end(), [&](const FormatDesc& f) {
    return f.pixelformat == request.pixelformat;
  });
  if (!has) {
    std::string list;
    for (const FormatDesc& f : *offered) {
      list += (list.empty() ? "" : ", ") + fourccName(f.pixelformat) + " (" + f.description + ")";
    }
    return Error::device(node + ": " + request.role + " format " + wanted +
                         " is not offered; the node offers " +
                         (list.empty() ? "no formats" : list));
  }
  Result<std::vector<FrameSizeRange>> sizes = device.frameSizes(request.pixelformat);
  if (!sizes) {
    return sizes.error();
  }
  // A driver that enumerates no sizes leaves the check to S_FMT below.
  const bool size_ok =
      sizes->empty() || std::any_of(sizes->begin(), sizes->end(), [&](const FrameSizeRange& r) {
        return r.contains(request.width, request.height);
      });
  if (!size_ok) {
    std::string list;
    for (const FrameSizeRange& r : *sizes) {
      list += (list.empty() ? "" : ", ") + rangeText(r);
    }
    return Error::device(node + ": " + request.role + " " + wanted + " " +
                         sizeText(request.width, request.height) + " is not offered; " + wanted +
                         " sizes: " + list);
  }
  PixFormat ask;
  ask.width = request.width;
  ask.height = request.height;
  ask.pixelformat = request.pixelformat;
  Result<PixFormat> set = device.setFormat(ask);
  if (!set) {
    return set.error();
  }
  if (set->pixelformat != request.pixelformat || set->width != request.width ||
      set->height != request.height) {
    return Error::device(node + ": VIDIOC_S_FMT: asked for " + wanted + " " +
                         sizeText(request.width, request.height) + ", the driver set " +
                         fourccName(set->pixelformat) + " " + sizeText(set->width, set->height));
  }
  // A node without S_PARM keeps its own pace; one that grants another rate
  // is taken at that rate. The caller logs either.
  Result<std::optional<double>> rate = device.setFrameRate(request.fps);
  if (!rate) {
    return rate.error();
  }
  set->fps = *rate;
  return set;
}

}  // namespace lenslet::hal::v4l2

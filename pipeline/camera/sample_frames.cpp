#include "pipeline/camera/sample_frames.h"

#include <string>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/core/shipped_files.h"

namespace lenslet {

namespace {

constexpr SampleFrame kFrames[] = {
    {"kinect2-overhead", "kinect2-overhead.toml", "depth_0_mm.png", 1000, "color_0.png"},
    {"pcl-milk-carton", "pcl-milk-carton.toml", "depth_mm.png", 1000, "color.png"},
    {"tum-fr3-office", "tum-fr3-office.toml", "depth.png", 5000, "color.png"},
};

}  // namespace

std::span<const SampleFrame> sampleFrames() {
  return kFrames;
}

Result<RgbdFrame> loadSampleFrame(const SampleFrame& frame) {
  const auto dir = findShipped(ShippedKind::Rgbd, frame.name);
  if (!dir) {
    return Error::configuration(std::string("the real frame rgbd/") + frame.name +
                                " is not installed");
  }
  const auto camera_file = findShipped(ShippedKind::Cameras, frame.camera);
  if (!camera_file) {
    return Error::configuration(std::string("the camera file cameras/") + frame.camera +
                                " is not installed");
  }
  auto camera = loadCameraFile(*camera_file);
  if (!camera) {
    return camera.error();
  }
  return loadRgbdFrame(*camera, *dir / frame.depth, frame.units_per_metre, *dir / frame.color);
}

}  // namespace lenslet

#include "sim/hal/plane_generator.h"

#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

#include "hal/settings_reader.h"

namespace lenslet::sim {
namespace {

// Kinect v2 depth-camera intrinsics (typical factory values), scaled to the
// requested resolution.
Intrinsics kinectLikeIntrinsics(int width, int height) {
  Intrinsics k;
  k.width = 512;
  k.height = 424;
  k.fx = 365.5;
  k.fy = 365.5;
  k.cx = 255.5;
  k.cy = 211.5;
  return k.scaled(width / 512.0, height / 424.0);
}

}  // namespace

PlaneFrameGenerator::PlaneFrameGenerator(PlaneSpec spec) : spec_(spec) {
  if (spec_.width <= 0 || spec_.height <= 0 || !(spec_.depth_mm > 0) || spec_.wrap <= 0 ||
      !(spec_.depth_mm + (spec_.wrap - 1) * spec_.step_mm > 0)) {
    throw std::invalid_argument("PlaneFrameGenerator: size, depth and wrap must be positive");
  }
  camera_.depth = kinectLikeIntrinsics(spec_.width, spec_.height);
  camera_.depth.width = spec_.width;
  camera_.depth.height = spec_.height;
  camera_.color = camera_.depth;  // registered: same intrinsics, identity extrinsics
}

Result<std::unique_ptr<FrameGenerator>> PlaneFrameGenerator::create(
    const hal::BackendContext& ctx) {
  PlaneSpec spec;
  hal::SettingsReader reader(ctx);
  reader.integer("width", 8, 4096, spec.width);
  reader.integer("height", 8, 4096, spec.height);
  reader.number("depth_mm", 1.0, 100000.0, spec.depth_mm);
  reader.number("step_mm", -1000.0, 1000.0, spec.step_mm);
  reader.integer("wrap", 1, 1000000, spec.wrap);
  if (!reader.failed() && !(spec.depth_mm + (spec.wrap - 1) * spec.step_mm > 0)) {
    reader.fail("step_mm", "makes the depth of the last frame before the wrap non-positive");
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  return std::unique_ptr<FrameGenerator>(std::make_unique<PlaneFrameGenerator>(spec));
}

double PlaneFrameGenerator::depthOf(uint64_t sequence) const {
  return spec_.depth_mm +
         static_cast<double>(sequence % static_cast<uint64_t>(spec_.wrap)) * spec_.step_mm;
}

RgbdFrame PlaneFrameGenerator::generate(int64_t t_ns, uint64_t sequence) {
  RgbdFrame frame;
  frame.depth_mm = cv::Mat(spec_.height, spec_.width, CV_32FC1,
                           cv::Scalar(static_cast<float>(depthOf(sequence))));
  frame.color = cv::Mat(spec_.height, spec_.width, CV_8UC3,
                        cv::Scalar(static_cast<double>(sequence & 0xff),
                                   static_cast<double>((sequence >> 8) & 0xff), 128.0));
  frame.camera = camera_;
  frame.sequence = sequence;
  frame.timestamp_ns = t_ns;
  return frame;
}

}  // namespace lenslet::sim

#pragma once
// The simplest analytic scene: a fronto-parallel plane filling the view of a
// Kinect v2-like depth camera, with a colour camera registered to it. The
// frame encodes its sequence number, so a consumer (or a test) can tell
// frames apart by content: depth = depth_mm + (sequence % wrap) * step_mm,
// and the colour is (B, G, R) = (sequence & 255, (sequence >> 8) & 255, 128).
//
// Settings ([camera.sim.plane]): width, height, depth_mm, step_mm, wrap.

#include <cstdint>
#include <memory>

#include "hal/backend_registry.h"
#include "pipeline/core/result.h"
#include "sim/hal/frame_generator.h"

namespace lenslet::sim {

struct PlaneSpec {
  int width = 512;  // depth and colour resolution (Kinect v2 depth: 512 x 424)
  int height = 424;
  double depth_mm = 1500.0;
  double step_mm = 1.0;
  int wrap = 1000;
};

class PlaneFrameGenerator final : public FrameGenerator {
 public:
  // Throws std::invalid_argument for a non-positive size, depth or wrap.
  explicit PlaneFrameGenerator(PlaneSpec spec = {});

  // The "plane" generator's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<FrameGenerator>> create(const hal::BackendContext& ctx);

  RgbdFrame generate(int64_t t_ns, uint64_t sequence) override;

  // The depth at which `sequence` is drawn.
  double depthOf(uint64_t sequence) const;
  const PlaneSpec& spec() const { return spec_; }

 private:
  PlaneSpec spec_;
  CameraModel camera_;
};

}  // namespace lenslet::sim

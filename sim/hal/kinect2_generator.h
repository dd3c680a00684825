#pragma once
// The simulated Kinect v2 (sim/world) as a frame source of SimCamera: each
// frame is ray-traced from a scene at its capture time, with the real unit's
// calibration and the Kinect v2 noise model, seeded per frame.
//
// Settings ([camera.sim.kinect2]):
//   scene = "basic"        built-in name (basic, complicated, multi) or a scene file
//   camera_file = "..."    a camera file (default: Kinect v2 unit 196605135147)
//   seed = 1               noise seed (same seed, same frames)
//   noise = true           the Kinect v2 noise and artefact model
//   render_color = true    false: black colour, for depth-only runs

#include <memory>

#include "hal/backend_registry.h"
#include "pipeline/core/result.h"
#include "sim/hal/frame_generator.h"
#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet::sim {

class Kinect2FrameGenerator final : public FrameGenerator {
 public:
  Kinect2FrameGenerator(const SceneDescription& scene, Kinect2SimSpec spec, int threads = 0);

  // The "kinect2" generator's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<FrameGenerator>> create(const hal::BackendContext& ctx);

  RgbdFrame generate(int64_t t_ns, uint64_t sequence) override;

 private:
  SimulatedKinect2 kinect_;
};

}  // namespace lenslet::sim

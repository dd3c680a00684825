#pragma once
// Where the simulated depth camera's frames come from: a strategy that draws
// the frame for a capture time and a sequence number (an analytic scene, a
// ray-traced world, a replay from disk). SimCamera owns one and calls it on
// its own thread, the way a device fills a buffer.
//
// Generators are chosen by name in [camera.sim] (generator = "plane") and
// registered like backends, so that other sim modules (the synthetic world's
// SimulatedKinect2) can add theirs without this folder knowing them.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hal/backend_registry.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"

namespace lenslet::sim {

class FrameGenerator {
 public:
  virtual ~FrameGenerator();

  // The frame captured at t_ns with this sequence. The caller (SimCamera)
  // sets frame.sequence and frame.timestamp_ns afterwards, so a generator
  // need not. Never called concurrently.
  // Runs on: the SimCamera's thread.
  virtual RgbdFrame generate(int64_t t_ns, uint64_t sequence) = 0;
};

// ctx.settings is the generator's own table ([camera.sim.<name>]), or nullptr.
using FrameGeneratorFactory =
    std::function<Result<std::unique_ptr<FrameGenerator>>(const hal::BackendContext& ctx)>;

// Throws std::logic_error for an empty or duplicate name.
// Runs on: any thread (start-up).
void registerFrameGenerator(const std::string& name, FrameGeneratorFactory factory);

// An unknown name is an Error listing the registered ones.
Result<std::unique_ptr<FrameGenerator>> createFrameGenerator(std::string_view name,
                                                             const hal::BackendContext& ctx);
std::vector<std::string> frameGenerators();

}  // namespace lenslet::sim

#pragma once
// lensletd --bench-live: a recorded Kinect v2 session played through the
// service's whole path on wall-clock time (see live_bench.cpp). Built into
// lensletd only (not the firmware library): it needs the simulated parts.

#include <string>

#include "config/unit_config.h"

namespace lenslet::firmware {

struct LiveBenchOptions {
  UnitConfig config;           // from lensletd --config, or the defaults
  std::string frame_dir;       // empty: the shipped rgbd/kinect2-overhead
  double seconds = 10;         // the measured window
  double warm_up_seconds = 2;  // before it: the renderer's first frames, not measured
};

// Returns the process exit status.
int runLiveBench(const LiveBenchOptions& options);

}  // namespace lenslet::firmware

#pragma once
// lenslet bench --live: a recorded Kinect v2 session played through the
// service's whole path on wall-clock time (see bench_live.cpp).

#include <string>

namespace lenslet::tool {

struct LiveBenchOptions {
  std::string config;          // unit configuration; empty: the built-in defaults
  std::string frame_dir;       // empty: the shipped rgbd/kinect2-overhead
  double seconds = 10;         // the measured window
  double warm_up_seconds = 2;  // before it: the renderer's first frames, not measured
};

// Returns the process exit status.
int runLiveBench(const LiveBenchOptions& options);

}  // namespace lenslet::tool

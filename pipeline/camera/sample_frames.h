#pragma once
// The real RGB-D frames Lenslet ships (tests/data/rgbd, installed under
// share/lenslet/rgbd), with the camera file of each: what `lenslet eval`
// and the tests measure real silhouettes on.

#include <span>

#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"

namespace lenslet {

struct SampleFrame {
  const char* name;    // the folder under rgbd/
  const char* camera;  // the camera file under cameras/
  const char* depth;   // file names within the folder
  double units_per_metre;
  const char* color;
};

std::span<const SampleFrame> sampleFrames();

// Through the shipped folders (pipeline/core/shipped_files.h); a frame that
// is not installed is a configuration error naming where it was looked for.
Result<RgbdFrame> loadSampleFrame(const SampleFrame& frame);

}  // namespace lenslet

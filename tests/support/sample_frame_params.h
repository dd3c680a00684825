#pragma once
// The shipped real frames (pipeline/camera/sample_frames.h) as GoogleTest
// parameters: one list for every suite that runs over them.

#include <ostream>
#include <string>

#include <gtest/gtest.h>

#include "pipeline/camera/sample_frames.h"

namespace lenslet {

// Names the frame in test output instead of dumping its bytes.
inline void PrintTo(const SampleFrame& frame, std::ostream* os) {
  *os << frame.name;
}

inline auto sampleFrameParams() {
  return ::testing::ValuesIn(sampleFrames().begin(), sampleFrames().end());
}

// "kinect2-overhead" -> "kinect2_overhead": test names allow no '-'.
inline std::string sampleFrameTestName(const ::testing::TestParamInfo<SampleFrame>& info) {
  std::string name = info.param.name;
  for (char& c : name) {
    c = c == '-' ? '_' : c;
  }
  return name;
}

}  // namespace lenslet

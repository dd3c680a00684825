#pragma once
// Content for the simulated Kinect v2 in tests: parameter pages of the
// documented sizes, a raw depth frame and a colour JPEG.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "sim/kinect2_usb_double/kinect2_usb_double.h"

namespace lenslet::test {

// Pages of seeded bytes (sizes of docs/spec/kinect2-usb.md §2.5), a seeded raw depth frame, a
// 1920x1080 JPEG of `colour` (a gradient pattern when empty), mirrored as the
// device sends it.
sim::kinect2_usb_double::Kinect2Content kinect2TestContent(uint64_t seed,
                                                           const cv::Mat& colour = {});

// A scene the decoder can be checked against: a wall at 2000 mm with a box
// at 1400 mm, amplitude 1500; parameter pages of the typical values and
// synthetic P0 tables; raw depth made by kinect2::encodeRawDepth.
struct Kinect2Scene {
  cv::Mat depth_mm;  // the known depth map, un-mirrored 424x512
  sim::kinect2_usb_double::Kinect2Content content;
};
Kinect2Scene kinect2TestScene();

// The 1920x1080 BGR pattern kinect2TestContent encodes by default.
cv::Mat kinect2TestColour();

}  // namespace lenslet::test

#pragma once
// Content for the simulated Kinect v2 in tests: parameter pages of the
// documented sizes, a raw depth frame and a colour JPEG.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "sim/kinect2_usb/simulated_kinect2_device.h"

namespace lenslet::test {

// Pages of seeded bytes (sizes of spec 2.5), a seeded raw depth frame, a
// 1920x1080 JPEG of `colour` (a gradient pattern when empty).
sim::kinect2_usb::Kinect2Content kinect2TestContent(uint64_t seed, const cv::Mat& colour = {});

// The 1920x1080 BGR pattern kinect2TestContent encodes by default.
cv::Mat kinect2TestColour();

}  // namespace lenslet::test

#pragma once
// A recorded Kinect v2 frame made into what the USB double streams: the
// depth run backwards through the decoder's model (kinect2::encodeRawDepth,
// with the spec's typical parameters and synthetic P0 tables) and the colour
// as the 1920x1080 JPEG the device sends, mirrored as it sends it. The
// double repeats the frame at `frame_period_ms`, each with its own sequence
// and timestamp: a session for benchmarks of the whole live path.

#include <cstdint>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"
#include "sim/kinect2_usb_double/kinect2_usb_double.h"

namespace lenslet::sim::kinect2_usb_double {

// depth_mm: 424x512 CV_32FC1 (0 = no depth), un-mirrored; ir: the same size,
// CV_16UC1 or CV_32FC1 amplitude in the decoder's IR units; colour: CV_8UC3
// BGR of any size (resized to 1920x1080). A configuration Error names what
// does not fit.
Result<Kinect2Content> recordedSessionContent(const cv::Mat& depth_mm, const cv::Mat& ir,
                                              const cv::Mat& colour_bgr,
                                              double frame_period_ms = 33.333);

}  // namespace lenslet::sim::kinect2_usb_double

#pragma once
// Analytic RGB-D frames for tests: surfaces whose depth and colour are known
// in closed form, seen by a Kinect v2-like depth camera with a colour camera
// registered to it (same intrinsics) unless a test says otherwise.

#include <functional>

#include <opencv2/core/mat.hpp>

#include "pipeline/camera/rgbd_frame.h"

namespace lenslet::testing {

// Kinect v2-like depth intrinsics, no distortion.
Intrinsics kinectLikeDepth();

// Colour (BGR) of a surface point in camera coordinates (mm).
using Texture = std::function<cv::Vec3b(double x_mm, double y_mm)>;

// A fronto-parallel plane at depth z0 filling the view; colour image at the
// given colour intrinsics (registered: identity extrinsics).
RgbdFrame planeFrame(double z0_mm, const Texture& texture, const Intrinsics& depth,
                     const Intrinsics& color);

// A surface Z = height(X, Y) filling the view (solved per pixel by fixed-point
// iteration; height must vary slowly).
RgbdFrame heightFieldFrame(const std::function<double(double, double)>& height,
                           const Texture& texture, const Intrinsics& camera);

}  // namespace lenslet::testing

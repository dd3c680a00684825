#pragma once
// Computational integral-imaging reconstruction (docs/spec/optics.md §8): the display's own
// ray geometry run backwards onto a plane at distance z_r. The output covers
// the lens-array area as the viewer sees it (x right, y up, row 0 at the top).

#include <opencv2/core/mat.hpp>

#include "pipeline/optics/display_geometry.h"

namespace lenslet {

class ThreadPool;

// Output size: one pixel per EIA pixel pitch across the lens array
// (840 x 840 for the defaults). Throws std::invalid_argument for z_r <= 0 or
// an EIA of the wrong size (callers check user input first).
cv::Mat reconstructCiir(const cv::Mat& eia, const DisplayGeometry& display, double z_r,
                        ThreadPool* pool = nullptr);

// Output image size for a display.
cv::Size ciirSize(const DisplayGeometry& display);

}  // namespace lenslet

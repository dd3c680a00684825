#pragma once
// How well a model's silhouettes match the capture's, on the EIA: the point
// cloud's lit pixels are the footprint of the valid depth pixels, as the
// display shows them.
// - skins: the fraction of the model's lit pixels outside that footprint
//   dilated by 3 px (surfaces stretched across depth jumps);
// - missing: the fraction of the footprint closed by 5 px (the point
//   cloud's own holes filled) that the model leaves unlit (erosion, cuts).
// The morphology runs within each elemental image, so that two neighbouring
// images never merge.

#include <opencv2/core/mat.hpp>

#include "pipeline/optics/display_geometry.h"

namespace lenslet {

struct SilhouetteFigures {
  double skins = 0.0;    // fraction, 0 .. 1
  double missing = 0.0;  // fraction, 0 .. 1
};

// Both EIAs CV_8UC3 at the display's EIA size; a pixel is lit when it is not
// `background` (BGR). Throws std::invalid_argument for other sizes or types.
SilhouetteFigures measureSilhouettes(const cv::Mat& model_eia, const cv::Mat& points_eia,
                                     const DisplayGeometry& display,
                                     const cv::Vec3b& background = cv::Vec3b(0, 0, 0));

// The same two figures against a footprint measured from the depth pixels
// themselves (depthFootprintMask, each pixel's own tile), with one EIA pixel
// of tolerance each way for the two rasterisations: skins = the model's lit
// pixels outside the footprint dilated by 1 px, missing = the footprint
// eroded by 1 px left unlit. No closing: the tiles already cover what the
// pixels cover, and nothing more. Same preconditions; `footprint` CV_8UC1.
SilhouetteFigures measureSilhouettesAgainstFootprint(
    const cv::Mat& model_eia, const cv::Mat& footprint, const DisplayGeometry& display,
    const cv::Vec3b& background = cv::Vec3b(0, 0, 0));

}  // namespace lenslet

#pragma once
// The shading pass of the polygon EIA: each ray hit's colour coordinate is
// its triangle's three vertex coordinates (vertex_color_coords.h) weighted by
// the hit's barycentrics, then the colour image is sampled bilinearly there.
// No projection or distortion per pixel: that was done once per vertex.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/render/polygon_eia_renderer.h"

namespace lenslet {

// What shading samples: the colour image (CV_8UC3 BGR, any size) and the
// pixel of it that each mesh vertex sees (2 floats per vertex, NaN = none).
struct HitColorSource {
  const cv::Mat& image;
  const std::vector<float>& vertex_uv;
};

// Fills one elemental image of `eia` from the hits of the ray pass
// (eiaWidth x eiaHeight, row-major); pixels without a hit, or whose hit has
// no colour, get `background`.
// Runs on: any thread; lenses may be shaded concurrently (disjoint pixels).
void shadeLensHits(const DisplayGeometry& display, LensIndex lens,
                   const std::vector<PixelHit>& hits, const GridMesh& mesh,
                   const HitColorSource& color, const cv::Vec3b& background, cv::Mat& eia);

}  // namespace lenslet

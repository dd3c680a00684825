#pragma once
// Textures of the simulator's objects: procedural kinds rendered once into
// images, then sampled bilinearly at full resolution.

#include <opencv2/core/mat.hpp>

#include "sim/world/scene_description.h"

namespace lenslet::sim {

// The texture as a CV_8UC3 BGR image: procedural kinds rendered at
// desc.width_px x desc.height_px (a solid colour as 1 x 1), image textures
// shared with the description (not copied). Empty for VertexColor.
cv::Mat renderTexture(const TextureDesc& desc);

// Bilinear sample at texture coordinates (u, v) (u right, v down, [0, 1]
// spans the image), repeating outside [0, 1]; pixel centres sit at
// ((i + 0.5) / width, (j + 0.5) / height).
cv::Vec3b sampleTexture(const cv::Mat& texture, double u, double v);

}  // namespace lenslet::sim

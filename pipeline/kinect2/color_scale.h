#pragma once
// How finely the Kinect v2's colour JPEG must be decoded for the EIA
// (docs/PERFORMANCE.md, "Shading and colour"). The EIA resolves, at its
// central depth plane L, one reconstructed pixel r = L p / g (p the panel's
// pixel pitch, g the gap): each panel pixel's footprint there. A depth pixel
// spans d reconstructed pixels (d = 1 in the paper's mapping; the mapping's
// scale times the subject's depth over f_depth, over r, in general), and a
// depth pixel spans s f_colour / f_depth colour pixels of the image decoded
// at scale s. The colour does not lose what the EIA shows while
// s f_colour / f_depth >= d, so the smallest libjpeg-turbo factor k/8 with
// k / 8 >= d f_depth / f_colour is enough; of those, 1/8, 1/4 and 1/2 are
// the ones that also cost less than the full size.

namespace lenslet::kinect2 {

// k in {1, 2, 4, 8}: the decode factor k/8. reconstructed_per_depth_pixel (d
// above) and color_px_per_depth_px (f_colour / f_depth at full resolution)
// must be > 0; throws std::invalid_argument otherwise.
int colorScaleEighths(double reconstructed_per_depth_pixel, double color_px_per_depth_px);

}  // namespace lenslet::kinect2

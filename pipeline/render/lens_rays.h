#pragma once
// The rays of one elemental image (docs/spec/optics.md §4): one per pixel q
// of the lens, the line through q and the lens centre c, clipped to the
// model's bounding box. Made in float from the slope formula: the ray of
// pixel (x, y) has lateral slopes sx = (c_x - q_x) / g and sy = (c_y - q_y) / g,
// sx depending on the column alone and sy on the row alone, so that the
// divisions (origins, box slabs) are done once per column and row and each
// pixel only needs its normalisation.

#include <cstddef>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/render/packet_tracer.h"
#include "pipeline/render/render_spec.h"

namespace lenslet {

// Fills `rays` (resized to the lens's pixels) with the rays of `lens` that
// can reach `bounds` (valid = -1; the others 0), and returns how many there
// are:
// - Orthoscopic pickup: from the plane z = bounds.hi.z + 1 mm back toward the
//   lens, so that the first hit is the surface nearest the viewer.
// - Direct pickup: from the lens centre toward +z.
// Directions are unit vectors; [tnear, tfar] is the stretch inside `bounds`
// with 1 mm of slack either side (0 when none can reach it, found
// for the whole lens at once first).
// Runs on: any thread.
size_t makeLensRays(const DisplayGeometry& display, LensIndex lens, Pickup pickup,
                    const Aabb& bounds, LensRays& rays);

}  // namespace lenslet

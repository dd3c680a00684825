// The float rays made per lens from the slope formula against the same rays
// computed per pixel in double from the optics (pixel centre, lens centre,
// unit direction, slab test against the model's box).

#include "pipeline/render/lens_rays.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace lenslet {
namespace {

struct DoubleRay {
  Vec3 origin, dir;
  double t_in = 0, t_out = 0;  // inside the box for t in [t_in, t_out]
  bool reaches() const { return t_in <= t_out; }
};

DoubleRay doubleRay(const DisplayGeometry& display, LensIndex lens, PixelIndex pixel, Pickup pickup,
                    const Aabb& box) {
  const Vec3 c = display.lensCenter(lens);
  const Vec3 d = normalized(c - display.pixelCenter(pixel));
  DoubleRay r;
  if (pickup == Pickup::Orthoscopic) {
    r.origin = c + d * ((box.hi.z + 1.0) / d.z);
    r.dir = -d;
  } else {
    r.origin = c;
    r.dir = d;
  }
  r.t_in = 0.0;
  r.t_out = 1e30;
  const double o[3] = {r.origin.x, r.origin.y, r.origin.z};
  const double v[3] = {r.dir.x, r.dir.y, r.dir.z};
  const double lo[3] = {box.lo.x, box.lo.y, box.lo.z}, hi[3] = {box.hi.x, box.hi.y, box.hi.z};
  for (int k = 0; k < 3; ++k) {
    const double a = (lo[k] - o[k]) / v[k], b = (hi[k] - o[k]) / v[k];
    r.t_in = std::max(r.t_in, std::min(a, b));
    r.t_out = std::min(r.t_out, std::max(a, b));
  }
  return r;
}

Aabb box(Vec3 lo, Vec3 hi) {
  Aabb b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

struct Worst {
  double dir = 0, origin = 0, t = 0;
  size_t rays = 0, grazing = 0, skipped_lenses = 0, partial_lenses = 0;
};

// Every lens of the default display, both pickups.
Worst compareAll(const Aabb& bounds, Pickup pickup) {
  const DisplayGeometry display{DisplaySpec{}};
  Worst w;
  LensRays rays;
  for (int j = 0; j < display.lensesY(); ++j) {
    for (int i = 0; i < display.lensesX(); ++i) {
      const LensIndex lens{i, j};
      const size_t active = makeLensRays(display, lens, pickup, bounds, rays);
      const PixelSpan cols = display.columnSpan(i), rows = display.rowSpan(j);
      EXPECT_EQ(rays.width, cols.size());
      EXPECT_EQ(rays.height, rows.size());
      EXPECT_EQ(rays.x0, cols.begin);
      EXPECT_EQ(rays.y0, rows.begin);
      size_t valid = 0, reaching = 0;
      for (int y = rows.begin; y < rows.end; ++y) {
        for (int x = cols.begin; x < cols.end; ++x) {
          const size_t k = static_cast<size_t>(y - rows.begin) * cols.size() + (x - cols.begin);
          const DoubleRay r = doubleRay(display, lens, {x, y}, pickup, bounds);
          const bool in = rays.valid[k] != 0;
          valid += in ? 1 : 0;
          reaching += r.reaches() ? 1 : 0;
          if (in != r.reaches()) {
            // Only a ray that grazes the box (an edge or corner: the box's
            // whole-millimetre faces meet some pixel rays exactly) may fall
            // the other way.
            EXPECT_LT(std::abs(r.t_in - r.t_out), 1e-3)
                << "lens " << i << "," << j << " pixel " << x << "," << y;
            ++w.grazing;
            continue;
          }
          if (!in) {
            continue;
          }
          ++w.rays;
          const Vec3 dir{rays.dir_x[k], rays.dir_y[k], rays.dir_z[k]};
          const Vec3 origin{rays.org_x[k], rays.org_y[k], rays.org_z[k]};
          w.dir = std::max(w.dir, norm(dir - r.dir));
          w.origin = std::max(w.origin, norm(origin - r.origin));
          w.t = std::max({w.t, std::abs(rays.tnear[k] - std::max(0.0, r.t_in - 1.0)),
                          std::abs(rays.tfar[k] - (r.t_out + 1.0))});
        }
      }
      EXPECT_EQ(active, valid);
      w.skipped_lenses += active == 0 ? 1 : 0;
      w.partial_lenses += active > 0 && active < rays.valid.size() ? 1 : 0;
      if (active == 0) {
        // A lens skipped as a whole has no ray that reaches the box.
        EXPECT_EQ(reaching, 0u) << "lens " << i << "," << j;
      }
    }
  }
  return w;
}

void expectClose(const Worst& w, const std::string& what) {
  // Float rays: directions to a few float ulps of a unit vector, origins
  // (up to ~120 mm from the display's centre) and distances (up to ~200 mm)
  // to a few ulps of their size.
  EXPECT_LT(w.dir, 1e-6) << what;
  EXPECT_LT(w.origin, 1e-4) << what;
  EXPECT_LT(w.t, 1e-3) << what;
  std::printf(
      "%s: %zu rays, directions within %.2g, origins within %.2g mm, t within %.2g mm; %zu "
      "grazing the box taken the other way\n",
      what.c_str(), w.rays, w.dir, w.origin, w.t, w.grazing);
}

TEST(LensRays, FloatRaysMatchThePerPixelDoubleOptics) {
  for (const Pickup pickup : {Pickup::Orthoscopic, Pickup::Direct}) {
    const std::string name = pickup == Pickup::Direct ? "direct" : "orthoscopic";
    // A model filling most of the array around the central depth plane.
    const Worst big = compareAll(box({-60, -50, 20}, {70, 40, 90}), pickup);
    EXPECT_GT(big.rays, 400000u) << name;
    EXPECT_GT(big.partial_lenses, 10u) << name;  // the box's edges cut lenses
    expectClose(big, name + " large box");
    // A small model: most lenses are skipped whole.
    const Worst small = compareAll(box({-5, -8, 30}, {6, 4, 36}), pickup);
    EXPECT_GT(small.skipped_lenses, 100u) << name;
    EXPECT_GT(small.rays, 1000u) << name;
    expectClose(small, name + " small box");
    // A box through the lens plane: direct rays start inside it.
    const Worst straddle = compareAll(box({-30, -30, -5}, {30, 30, 15}), pickup);
    EXPECT_GT(straddle.rays, 1000u) << name;
    expectClose(straddle, name + " box through the lens plane");
  }
}

TEST(LensRays, EmptyBoundsGiveNoRays) {
  const DisplayGeometry display{DisplaySpec{}};
  LensRays rays;
  EXPECT_EQ(makeLensRays(display, {3, 4}, Pickup::Orthoscopic, Aabb{}, rays), 0u);
  EXPECT_EQ(rays.width, display.columnSpan(3).size());
  EXPECT_TRUE(std::all_of(rays.valid.begin(), rays.valid.end(), [](int32_t v) { return v == 0; }));
}

}  // namespace
}  // namespace lenslet

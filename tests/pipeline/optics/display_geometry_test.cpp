// Every formula of docs/spec/optics.md against hand-computed cases.

#include "pipeline/optics/display_geometry.h"

#include <cmath>

#include <gtest/gtest.h>

#include "pipeline/optics/display_mapping.h"

namespace lenslet {
namespace {

DisplaySpec paperSpec() {
  return DisplaySpec{};
}  // Table 1: 30 x 30, 5 mm, 28 px per lens

DisplaySpec exactSpec() {
  DisplaySpec s;
  s.pixels_per_lens = 0;  // 5 / 0.1796 = 27.84 px per lens
  return s;
}

TEST(DisplayGeometry, LensCentresAreCentresNotCorners) {
  const DisplayGeometry d(paperSpec());
  // c_ij = ((i + 1/2 - 15) 5, (15 - j - 1/2) 5, 0)
  EXPECT_EQ(d.lensCenter({0, 0}), (Vec3{-72.5, 72.5, 0}));
  EXPECT_EQ(d.lensCenter({29, 29}), (Vec3{72.5, -72.5, 0}));
  EXPECT_EQ(d.lensCenter({15, 14}), (Vec3{2.5, 2.5, 0}));
}

TEST(DisplayGeometry, CentralDepthPlane) {
  DisplaySpec s;
  s.focal_length_mm = 10;
  s.gap_mm = 430.0 / 33.0;
  EXPECT_NEAR(DisplayGeometry(s).centralDepthPlane(), 43.0, 1e-9);  // g f / (g - f)
  s.gap_mm = 5;  // g < f: virtual image behind the array, -g f / (f - g) = -50 / 5
  EXPECT_NEAR(DisplayGeometry(s).centralDepthPlane(), -10.0, 1e-12);
  s.gap_mm = 10;  // focused mode
  EXPECT_TRUE(std::isinf(DisplayGeometry(s).centralDepthPlane()));
}

TEST(DisplayGeometry, IntegerProfileGivesThePapersEia) {
  const DisplayGeometry d(paperSpec());
  EXPECT_EQ(d.eiaWidth(), 840);
  EXPECT_EQ(d.eiaHeight(), 840);
  EXPECT_DOUBLE_EQ(d.pixelPitch(), 5.0 / 28.0);
  // Centred on the 3840 x 2160 panel.
  EXPECT_EQ(d.eiaOffsetX(), 1500);
  EXPECT_EQ(d.eiaOffsetY(), 660);
  for (int i = 0; i < 30; ++i) {
    EXPECT_EQ(d.columnSpan(i).begin, 28 * i);
    EXPECT_EQ(d.columnSpan(i).size(), 28);
  }
  EXPECT_EQ(d.lensOfPixel({27, 28})->i, 0);
  EXPECT_EQ(d.lensOfPixel({27, 28})->j, 1);
  EXPECT_EQ(d.lensOfPixel({839, 0})->i, 29);
}

TEST(DisplayGeometry, ExactRatioAssignsPixelsByCellWithDrift) {
  const DisplayGeometry d(exactSpec());
  // 150 / 0.1796 = 835.19 -> 836 pixels cover the array.
  EXPECT_EQ(d.eiaWidth(), 836);
  // Pixel x centre = (px + 0.5 - 418) * 0.1796; lens = floor(x / 5 + 15).
  // px 27: x = -70.1338 -> 0.973 -> lens 0.   px 28: x = -69.9542 -> 1.009 -> lens 1.
  EXPECT_EQ(d.lensOfPixel({27, 400})->i, 0);
  EXPECT_EQ(d.lensOfPixel({28, 400})->i, 1);
  // px 55: x = -65.1050 -> 1.979 -> lens 1.   px 56: x = -64.9254 -> 2.015 -> lens 2.
  EXPECT_EQ(d.lensOfPixel({55, 400})->i, 1);
  EXPECT_EQ(d.lensOfPixel({56, 400})->i, 2);
  // Lens 15 starts at x = 0: px = 418 - 0.5 -> first centre inside is px 418.
  EXPECT_EQ(d.columnSpan(15).begin, 418);
  // Some lenses get 27 pixels, some 28: the ratio is not an integer.
  int sizes27 = 0, sizes28 = 0, total = 0;
  for (int i = 0; i < 30; ++i) {
    const int n = d.columnSpan(i).size();
    sizes27 += n == 27;
    sizes28 += n == 28;
    total += n;
  }
  EXPECT_EQ(sizes27 + sizes28, 30);
  EXPECT_GT(sizes27, 0);
  EXPECT_GT(sizes28, 0);
  EXPECT_EQ(total, 836);
}

TEST(DisplayGeometry, RayDirectionThroughLensCentre) {
  const DisplayGeometry d(paperSpec());
  // Pixel (0, 0): q = ((0.5 - 420) 5/28, (420 - 0.5) 5/28, -g) = (-74.91071, 74.91071, -13.03030)
  // lens (0, 0) at (-72.5, 72.5, 0): c - q = (2.410714, -2.410714, 13.030303),
  // |c - q| = sqrt(2 * 5.811543 + 169.788797) = 13.468923.
  const Vec3 dir = *d.rayDirection({0, 0});
  EXPECT_NEAR(dir.x, 2.410714 / 13.468923, 1e-6);
  EXPECT_NEAR(dir.y, -2.410714 / 13.468923, 1e-6);
  EXPECT_NEAR(dir.z, 13.030303 / 13.468923, 1e-6);
  // A pixel under the lens centre sends its light straight along +z... nearly:
  // pixel (434, 434) is the first pixel right/below the centre of lens (15, 15).
  const Vec3 q = d.pixelCenter({434, 434});
  EXPECT_NEAR(q.x, 2.5 + 0.5 * 5.0 / 28.0, 1e-12);
  EXPECT_NEAR(q.y, -2.5 - 0.5 * 5.0 / 28.0, 1e-12);
}

TEST(DisplayGeometry, PointProjectionThroughALens) {
  const DisplayGeometry d(paperSpec());
  // P = (1, 2, 43), lens (15, 15) at (2.5, -2.5): q = c + (c - P) g / 43, g / 43 = 0.3030303
  const Vec3 q = d.projectThroughLens({1, 2, 43}, {15, 15});
  EXPECT_NEAR(q.x, 2.5 + 1.5 * 0.3030303, 1e-6);   // 2.954545
  EXPECT_NEAR(q.y, -2.5 - 4.5 * 0.3030303, 1e-6);  // -3.863636
  EXPECT_NEAR(q.z, -430.0 / 33.0, 1e-12);
  // Pixel containing q: floor(2.954545 / 0.178571 + 420) = 436, floor(420 + 21.636) = 441.
  EXPECT_EQ(*d.pixelAt(q.x, q.y), (PixelIndex{436, 441}));
  EXPECT_TRUE(d.cellContains({15, 15}, q.x, q.y));
}

TEST(DisplayGeometry, CiirLensRange) {
  const DisplayGeometry d(paperSpec());
  // z_r = 43: reach = p z / (2 g) = 5 * 43 / 26.0606 = 8.25 mm.
  // x = 0: centres -7.5, -2.5, 2.5, 7.5 are within 8.25 -> columns 13..16.
  EXPECT_EQ(d.ciirLensColumns(0.0, 43.0), (std::vector<int>{13, 14, 15, 16}));
  // x = 1: |c - 1| <= 8.25 -> c in {-7.5? no (8.5)} -> -2.5, 2.5, 7.5 -> columns 14..16.
  EXPECT_EQ(d.ciirLensColumns(1.0, 43.0), (std::vector<int>{14, 15, 16}));
  // y = 2 (rows count from the top): c_y in {7.5, 2.5, -2.5} -> rows 13, 14, 15.
  EXPECT_EQ(d.ciirLensRows(2.0, 43.0), (std::vector<int>{13, 14, 15}));
}

TEST(DisplayMapping, KeepsDepthOrderAndHandedness) {
  DisplayMapping m;
  m.anchor_mm = {10, 20, 1000};
  m.scale = 0.2;
  m.depth_scale = 0.1;
  m.central_depth_mm = 43;
  // x = s (X - X0), y = -s (Y - Y0), z = z_c - s_z (Z - Z0)
  const Vec3 p = m.toDisplay({60, 120, 900});
  EXPECT_NEAR(p.x, 10.0, 1e-12);
  EXPECT_NEAR(p.y, -20.0, 1e-12);
  EXPECT_NEAR(p.z, 53.0, 1e-12);  // nearer the camera -> nearer the viewer
  const Vec3 back = m.toCamera(p);
  EXPECT_NEAR(back.x, 60, 1e-9);
  EXPECT_NEAR(back.y, 120, 1e-9);
  EXPECT_NEAR(back.z, 900, 1e-9);
}

TEST(DisplayMapping, PaperLateralScale) {
  const DisplayGeometry d(paperSpec());
  // OP = z_CDP P / g = 43 * (5/28) / 13.0303 = 0.589286 mm; s = OP fx / Z0.
  const double op = 43.0 * (5.0 / 28.0) / (430.0 / 33.0);
  EXPECT_NEAR(op, 0.5893, 1e-4);
  EXPECT_NEAR(paperLateralScale(d, 364.42, 700.0), op * 364.42 / 700.0, 1e-12);
}

TEST(DisplayMapping, FillScaleAndDepthLimit) {
  const DisplayGeometry d(paperSpec());
  MappingSpec spec;
  spec.scale = ScaleMode::Fill;
  spec.fill_fraction = 0.8;
  spec.depth_gain = 1.0;
  spec.max_depth_extent_mm = 20.0;
  SubjectStats stats;
  stats.median_mm = {0, 0, 1000};
  stats.lo_mm = {-300, -100, 900};
  stats.hi_mm = {300, 100, 1200};
  const DisplayMapping m = computeMapping(spec, d, stats, 365.0, 43.0);
  // Lateral extent 600 mm -> 0.8 * 150 / 600 = 0.2.
  EXPECT_NEAR(m.scale, 0.2, 1e-12);
  // s_z would be 0.2, giving 300 * 0.2 = 60 mm of depth; capped to 20 / 300.
  EXPECT_NEAR(m.depth_scale, 20.0 / 300.0, 1e-12);
  EXPECT_EQ(m.anchor_mm, stats.median_mm);
  EXPECT_EQ(m.central_depth_mm, 43.0);

  // Smoothing blends with the previous frame's mapping.
  spec.smoothing = 0.75;
  DisplayMapping previous = m;
  previous.scale = 0.1;
  const DisplayMapping smoothed = computeMapping(spec, d, stats, 365.0, 43.0, previous);
  EXPECT_NEAR(smoothed.scale, 0.75 * 0.1 + 0.25 * 0.2, 1e-12);
}

// The kiosk's framing (Fill with anchor Auto) on hand-made extents, in the
// 150 x 150 mm array: a visitor taller than both frame_height_mm (500) and
// the array's square at their width is framed from the top of the head down
// 500 mm; a wide scene and a small object are framed whole.
TEST(DisplayMapping, FillFramesAVisitorFromTheTopOfTheHead) {
  const DisplayGeometry d(paperSpec());
  MappingSpec spec;
  spec.scale = ScaleMode::Fill;
  spec.anchor = AnchorMode::Auto;
  spec.fill_fraction = 0.8;
  spec.frame_height_mm = 500.0;
  spec.smoothing = 0.0;
  SubjectStats person;
  person.median_mm = {10, 150, 1050};  // in the torso
  person.lo_mm = {-200, -320, 950};    // camera y down: the top of the head is up
  person.hi_mm = {200, 460, 1150};
  person.outer_lo_mm = {-210, -330, 940};  // the outline: the hair's top at -330
  person.outer_hi_mm = {210, 470, 1160};
  const DisplayMapping m = computeMapping(spec, d, person, 365.0, 43.0);
  // Width 400, height 780 cropped to max(500, 400) = 500: s = 0.8 * 150 / 500.
  EXPECT_NEAR(m.scale, 0.24, 1e-12);
  // The median moved just enough to keep the outline inside 0.9 of the
  // array (half the fill margin to spare: 562.5 mm at this scale), from the
  // hair's top (-330) to the window's foot (-320 + 500): y in -101.25 ..
  // -48.75, x in -71.25 .. 71.25. Depth stays the median's.
  EXPECT_NEAR(m.anchor_mm.x, 10.0, 1e-12);
  EXPECT_NEAR(m.anchor_mm.y, -48.75, 1e-9);
  EXPECT_NEAR(m.anchor_mm.z, 1050.0, 1e-12);
  // The hair's top 67.5 mm above the array's centre: 7.5 mm (1.5 lenses)
  // inside its 75 mm half-height; the shoulders inside too.
  EXPECT_NEAR(m.toDisplay({0, -330, 1000}).y, 67.5, 1e-9);
  EXPECT_NEAR(m.toDisplay({210, 0, 1000}).x, 48.0, 1e-9);

  SubjectStats room;
  room.median_mm = {0, 0, 3000};
  room.lo_mm = {-2000, -1000, 2000};
  room.hi_mm = {2000, 1500, 4000};
  room.outer_lo_mm = room.lo_mm;
  room.outer_hi_mm = room.hi_mm;
  const DisplayMapping wide = computeMapping(spec, d, room, 365.0, 43.0);
  EXPECT_NEAR(wide.scale, 0.8 * 150.0 / 4000.0, 1e-12);  // the width binds: whole
  EXPECT_EQ(wide.anchor_mm, room.median_mm);             // fits around the median: unmoved

  SubjectStats bottle;
  bottle.median_mm = {0, 0, 900};
  bottle.lo_mm = {-40, -150, 880};
  bottle.hi_mm = {40, 150, 920};
  bottle.outer_lo_mm = bottle.lo_mm;
  bottle.outer_hi_mm = bottle.hi_mm;
  const DisplayMapping small = computeMapping(spec, d, bottle, 365.0, 43.0);
  EXPECT_NEAR(small.scale, 0.8 * 150.0 / 300.0, 1e-12);  // under 500 mm: whole
  EXPECT_EQ(small.anchor_mm, bottle.median_mm);

  // frame_height_mm = 0 frames the visitor whole: 0.8 * 150 / 780; the
  // outline (-330 .. 470) inside 877.5 mm puts the anchor at most at 108.75.
  spec.frame_height_mm = 0.0;
  const DisplayMapping whole = computeMapping(spec, d, person, 365.0, 43.0);
  EXPECT_NEAR(whole.scale, 120.0 / 780.0, 1e-12);
  EXPECT_NEAR(whole.anchor_mm.y, 108.75, 1e-9);
}

// The paper's profile keeps its anchor: the median point, whatever the
// extent.
TEST(DisplayMapping, PaperScaleAnchorsAtTheMedian) {
  const DisplayGeometry d(paperSpec());
  MappingSpec spec;
  spec.scale = ScaleMode::Paper;
  spec.anchor = AnchorMode::Auto;
  spec.smoothing = 0.0;
  SubjectStats person;
  person.median_mm = {10, 150, 1050};
  person.lo_mm = {-200, -320, 950};
  person.hi_mm = {200, 460, 1150};
  const DisplayMapping m = computeMapping(spec, d, person, 365.0, 43.0);
  EXPECT_EQ(m.anchor_mm, person.median_mm);
  EXPECT_NEAR(m.scale, paperLateralScale(d, 365.0, 1050.0), 1e-12);
}

}  // namespace
}  // namespace lenslet

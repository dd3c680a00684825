#include "pipeline/optics/display_geometry.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace lenslet {

namespace {

int eiaPixels(int lenses, double pitch, double pixel_pitch, int pixels_per_lens) {
  if (pixels_per_lens > 0) {
    return lenses * pixels_per_lens;
  }
  // Every pixel whose centre can fall under the array; 1e-9 absorbs rounding
  // when the ratio is an integer.
  return static_cast<int>(std::ceil(lenses * pitch / pixel_pitch - 1e-9));
}

}  // namespace

DisplayGeometry::DisplayGeometry(const DisplaySpec& spec) : spec_(spec) {
  if (spec.lenses_x <= 0 || spec.lenses_y <= 0 || spec.lens_pitch_mm <= 0 || spec.gap_mm <= 0 ||
      spec.focal_length_mm <= 0 || spec.panel_pixel_pitch_mm <= 0 || spec.pixels_per_lens < 0) {
    throw std::invalid_argument("DisplayGeometry: non-positive lens array or panel parameter");
  }
  pixel_pitch_ = spec.pixels_per_lens > 0 ? spec.lens_pitch_mm / spec.pixels_per_lens
                                          : spec.panel_pixel_pitch_mm;
  eia_width_ = eiaPixels(spec.lenses_x, spec.lens_pitch_mm, pixel_pitch_, spec.pixels_per_lens);
  eia_height_ = eiaPixels(spec.lenses_y, spec.lens_pitch_mm, pixel_pitch_, spec.pixels_per_lens);
  offset_x_ =
      spec.eia_offset_x_px >= 0 ? spec.eia_offset_x_px : (spec.panel_width_px - eia_width_) / 2;
  offset_y_ =
      spec.eia_offset_y_px >= 0 ? spec.eia_offset_y_px : (spec.panel_height_px - eia_height_) / 2;

  column_spans_.assign(static_cast<size_t>(spec.lenses_x), PixelSpan{eia_width_, 0});
  for (int x = 0; x < eia_width_; ++x) {
    if (auto lens = lensOfPixel({x, 0}); lens) {
      PixelSpan& span = column_spans_[static_cast<size_t>(lens->i)];
      span.begin = std::min(span.begin, x);
      span.end = std::max(span.end, x + 1);
    }
  }
  row_spans_.assign(static_cast<size_t>(spec.lenses_y), PixelSpan{eia_height_, 0});
  for (int y = 0; y < eia_height_; ++y) {
    if (auto lens = lensOfPixel({eia_width_ / 2, y}); lens) {
      PixelSpan& span = row_spans_[static_cast<size_t>(lens->j)];
      span.begin = std::min(span.begin, y);
      span.end = std::max(span.end, y + 1);
    }
  }
}

double DisplayGeometry::centralDepthPlane() const {
  const double g = spec_.gap_mm;
  const double f = spec_.focal_length_mm;
  if (g > f) {
    return g * f / (g - f);
  }
  if (g < f) {
    return -g * f / (f - g);
  }
  return std::numeric_limits<double>::infinity();
}

Vec3 DisplayGeometry::lensCenter(LensIndex lens) const {
  const double p = spec_.lens_pitch_mm;
  return {(lens.i + 0.5 - spec_.lenses_x * 0.5) * p, (spec_.lenses_y * 0.5 - lens.j - 0.5) * p,
          0.0};
}

Vec3 DisplayGeometry::pixelCenter(PixelIndex pixel) const {
  return {(pixel.x + 0.5 - eia_width_ * 0.5) * pixel_pitch_,
          (eia_height_ * 0.5 - pixel.y - 0.5) * pixel_pitch_, -spec_.gap_mm};
}

std::optional<LensIndex> DisplayGeometry::lensAt(double x, double y) const {
  const double p = spec_.lens_pitch_mm;
  // Cells are [left, right) in x and (bottom, top] in y, so that the index is a
  // floor in the lens numbering (i from the left, j from the top).
  const int i = static_cast<int>(std::floor(x / p + spec_.lenses_x * 0.5));
  const int j = static_cast<int>(std::floor(spec_.lenses_y * 0.5 - y / p));
  if (i < 0 || i >= spec_.lenses_x || j < 0 || j >= spec_.lenses_y) {
    return std::nullopt;
  }
  return LensIndex{i, j};
}

std::optional<LensIndex> DisplayGeometry::lensOfPixel(PixelIndex pixel) const {
  const Vec3 q = pixelCenter(pixel);
  return lensAt(q.x, q.y);
}

bool DisplayGeometry::cellContains(LensIndex lens, double x, double y) const {
  auto at = lensAt(x, y);
  return at && *at == lens;
}

std::optional<PixelIndex> DisplayGeometry::pixelAt(double x, double y) const {
  const int px = static_cast<int>(std::floor(x / pixel_pitch_ + eia_width_ * 0.5));
  const int py = static_cast<int>(std::floor(eia_height_ * 0.5 - y / pixel_pitch_));
  if (px < 0 || px >= eia_width_ || py < 0 || py >= eia_height_) {
    return std::nullopt;
  }
  return PixelIndex{px, py};
}

std::optional<Vec3> DisplayGeometry::rayDirection(PixelIndex pixel) const {
  auto lens = lensOfPixel(pixel);
  if (!lens) {
    return std::nullopt;
  }
  return normalized(lensCenter(*lens) - pixelCenter(pixel));
}

Vec3 DisplayGeometry::projectThroughLens(const Vec3& point, LensIndex lens) const {
  if (point.z == 0.0) {
    throw std::invalid_argument("projectThroughLens: point on the lens plane");
  }
  const Vec3 c = lensCenter(lens);
  return c + (c - point) * (spec_.gap_mm / point.z);
}

namespace {

std::vector<int> lensesWithin(double coordinate, double z_r, double pitch, double gap, int count,
                              bool y_axis) {
  std::vector<int> lenses;
  const double reach = pitch * z_r / (2.0 * gap);
  for (int k = 0; k < count; ++k) {
    // Column centres run left to right, row centres top to bottom (y down).
    const double centre =
        y_axis ? (count * 0.5 - k - 0.5) * pitch : (k + 0.5 - count * 0.5) * pitch;
    if (std::abs(centre - coordinate) <= reach) {
      lenses.push_back(k);
    }
  }
  return lenses;
}

}  // namespace

std::vector<int> DisplayGeometry::ciirLensColumns(double x, double z_r) const {
  return lensesWithin(x, z_r, spec_.lens_pitch_mm, spec_.gap_mm, spec_.lenses_x, false);
}

std::vector<int> DisplayGeometry::ciirLensRows(double y, double z_r) const {
  return lensesWithin(y, z_r, spec_.lens_pitch_mm, spec_.gap_mm, spec_.lenses_y, true);
}

}  // namespace lenslet

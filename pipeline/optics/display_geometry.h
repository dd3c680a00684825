#pragma once
// The lens array and panel of docs/spec/optics.md §2-§4: lens centres, which panel pixel
// belongs to which lens, the rays the display emits, and the central depth
// plane. Display frame D: origin at the lens array's centre, x right, y up,
// z toward the viewer; the lens array is z = 0 and the panel z = -g.

#include <optional>
#include <vector>

#include "pipeline/core/vec3.h"
#include "pipeline/optics/display_spec.h"

namespace lenslet {

struct LensIndex {
  int i = 0;  // column, from the left
  int j = 0;  // row, from the top
  bool operator==(const LensIndex&) const = default;
};

struct PixelIndex {
  int x = 0;  // EIA column
  int y = 0;  // EIA row, 0 at the top
  bool operator==(const PixelIndex&) const = default;
};

// Half-open pixel range [begin, end) of one lens along one axis.
struct PixelSpan {
  int begin = 0;
  int end = 0;
  int size() const { return end - begin; }
};

class DisplayGeometry {
 public:
  // Throws std::invalid_argument for a physically meaningless spec (the
  // configuration loader has already refused such values with a message).
  explicit DisplayGeometry(const DisplaySpec& spec);

  const DisplaySpec& spec() const { return spec_; }
  int lensesX() const { return spec_.lenses_x; }
  int lensesY() const { return spec_.lenses_y; }
  double lensPitch() const { return spec_.lens_pitch_mm; }
  double gap() const { return spec_.gap_mm; }
  double focalLength() const { return spec_.focal_length_mm; }

  // The pixel pitch the EIA geometry uses: the panel's, or with the integer
  // profile lens_pitch / pixels_per_lens, so that each lens covers exactly N
  // pixels as in the paper (0.1786 instead of 0.1796 mm for the defaults).
  double pixelPitch() const { return pixel_pitch_; }
  int eiaWidth() const { return eia_width_; }
  int eiaHeight() const { return eia_height_; }
  // Top-left of the EIA on the panel (calibrated, or centred).
  int eiaOffsetX() const { return offset_x_; }
  int eiaOffsetY() const { return offset_y_; }

  // z_CDP = g f / (g - f) for g > f, -g f / (f - g) for g < f, +inf for g = f.
  double centralDepthPlane() const;

  // c_ij = ((i + 1/2 - Nx/2) p, (Ny/2 - j - 1/2) p, 0).
  Vec3 lensCenter(LensIndex lens) const;
  // Pixel centre on the panel plane z = -g.
  Vec3 pixelCenter(PixelIndex pixel) const;

  // The lens whose aperture cell contains (x, y); cells are half-open so that
  // every point belongs to at most one lens. nullopt outside the array.
  std::optional<LensIndex> lensAt(double x, double y) const;
  std::optional<LensIndex> lensOfPixel(PixelIndex pixel) const;
  bool cellContains(LensIndex lens, double x, double y) const;

  // The EIA pixel containing panel point (x, y); nullopt outside the EIA.
  std::optional<PixelIndex> pixelAt(double x, double y) const;
  // Continuous EIA pixel coordinates of (x, y) (pixel centres at integers).
  double pixelCoordX(double x) const { return x / pixel_pitch_ + eia_width_ * 0.5 - 0.5; }
  double pixelCoordY(double y) const { return eia_height_ * 0.5 - y / pixel_pitch_ - 0.5; }

  // Unit direction of the light that pixel sends through its lens centre,
  // d = (c - q) / |c - q| (toward +z). nullopt for a pixel outside every cell.
  std::optional<Vec3> rayDirection(PixelIndex pixel) const;

  // Projection of a display point through a lens centre onto the panel:
  // q = c + (c - P) g / z_P (q_z = -g). Requires z_P != 0.
  Vec3 projectThroughLens(const Vec3& point, LensIndex lens) const;

  // Lenses that a CIIR output point at lateral coordinate x (or y) and
  // distance z_r draws on: |c_x - x| <= p z_r / (2 g).
  std::vector<int> ciirLensColumns(double x, double z_r) const;
  std::vector<int> ciirLensRows(double y, double z_r) const;

  // Pixels of each lens column / row (pixels whose centre lies in the cell).
  const PixelSpan& columnSpan(int i) const { return column_spans_[static_cast<size_t>(i)]; }
  const PixelSpan& rowSpan(int j) const { return row_spans_[static_cast<size_t>(j)]; }

 private:
  DisplaySpec spec_;
  double pixel_pitch_;
  int eia_width_, eia_height_;
  int offset_x_, offset_y_;
  std::vector<PixelSpan> column_spans_, row_spans_;
};

}  // namespace lenslet

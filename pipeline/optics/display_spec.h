#pragma once
// The physical description of the display: lens array, gap and panel. Plain
// data; the configuration fills it, DisplayGeometry derives everything else.

namespace lenslet {

struct DisplaySpec {
  int lenses_x = 30;
  int lenses_y = 30;
  double lens_pitch_mm = 5.0;
  double focal_length_mm = 10.0;
  double gap_mm = 430.0 / 33.0;  // puts the central depth plane at 43 mm for f = 10 mm

  int panel_width_px = 3840;
  int panel_height_px = 2160;
  double panel_pixel_pitch_mm = 0.1796;

  // 0: the exact physical ratio lens_pitch / panel_pixel_pitch (27.84 px for
  // the defaults). N > 0: the paper's integer profile, N panel pixels per lens,
  // so the EIA is lenses_x * N pixels wide.
  int pixels_per_lens = 28;

  // Calibrated position of the EIA's top-left pixel on the panel. A negative
  // value centres the EIA on that axis.
  int eia_offset_x_px = -1;
  int eia_offset_y_px = -1;
};

}  // namespace lenslet

#pragma once
// How camera space is mapped into display space (docs/spec/optics.md §6).
// Plain data filled from the configuration.

#include "pipeline/core/vec3.h"

namespace lenslet {

enum class AnchorMode { Auto, Fixed };
// Fill: the subject fills fill_fraction of the lens array (with anchor Auto,
// it is framed: centred on its extent, its top kept in view). Paper: one
// depth pixel per reconstructed pixel at the anchor. Fixed: s = fixed_scale.
enum class ScaleMode { Fill, Paper, Fixed };

struct MappingSpec {
  AnchorMode anchor = AnchorMode::Auto;
  Vec3 fixed_anchor_mm{0, 0, 1000};  // camera frame, used when anchor == Fixed

  ScaleMode scale = ScaleMode::Fill;
  double fill_fraction = 0.8;  // of the lens array's width or height, whichever binds
  // Fill: a subject taller than both this and the array's shape at its
  // width is framed from its top down to this height (a visitor's head and
  // shoulders; the rest of the body leaves the array at the bottom). A wide
  // scene or a small object is framed whole. 0 = always whole.
  double frame_height_mm = 500.0;
  double fixed_scale = 0.1;  // display mm per camera mm, used when scale == Fixed

  double depth_gain = 1.0;            // s_z = s * depth_gain before the limit below
  double max_depth_extent_mm = 40.0;  // the display's usable depth range (s_z is capped to fit)

  // Working range of the camera; points outside are dropped. The kiosk's
  // 2 m drops the room behind a visitor at about 1 m (the camera reaches 4.5).
  double near_mm = 500.0;
  double far_mm = 2000.0;

  // Exponential smoothing of anchor and scale over video frames: 0 = none,
  // towards 1 = slower. Only the live service passes a previous mapping.
  double smoothing = 0.7;  // the kiosk's: a time constant of about 3 frames
};

}  // namespace lenslet

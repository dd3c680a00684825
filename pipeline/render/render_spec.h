#pragma once

#include <array>
#include <cstdint>

#include "pipeline/render/embree_isa.h"

namespace lenslet {

enum class Pickup {
  Orthoscopic,  // the viewer's nearest surface along each display ray (default)
  Direct,       // the paper's camera-array pickup from the lens plane (pseudoscopic)
};

struct RenderSpec {
  Pickup pickup = Pickup::Orthoscopic;
  std::array<uint8_t, 3> background_rgb{0, 0, 0};
  int threads = 0;                         // 0 = one per online core
  EmbreeIsa embree_isa = EmbreeIsa::Auto;  // Embree's kernel family for the polygon model
};

}  // namespace lenslet

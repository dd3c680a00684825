// The built-in scenes. Three after the seed paper's Fig. 12 (from a simple to
// a complex real object, and several objects): "basic", "complicated" and
// "multi". Everything sits 0.8-1.5 m from the camera, in front of a wall, with
// fine text and stripe textures so that the colour camera's resolution (about
// 1 mm per pixel at 1 m, against about 3 mm per depth pixel) matters. And the
// kiosk's demo subject, "visitor".

#include <array>
#include <string_view>

#include "sim/world/scene_description.h"

namespace lenslet::sim {

namespace {

constexpr std::string_view kBasic = R"toml(
name = "basic"
description = "Fig. 12, simple: one text-covered box turned to show three faces, 1.1 m away"
subject = ["box"]

[background]
distance_mm = 2400
texture = { type = "noise", seed = 11, feature_size = 0.02, colors = ["#8c867a", "#5a554c"], resolution = 1024 }

[[object]]
name = "box"
type = "box"
size_mm = [280, 280, 280]
pose = { position_mm = [0, 0, 1100], rotation_deg = [20, 35, 0] }
texture = { type = "text", text = "LENSLET integral imaging 0123456789 ", rows = 28, colors = ["#141414", "#f2ead2"] }
)toml";

constexpr std::string_view kComplicated = R"toml(
name = "complicated"
description = "Fig. 12, complex: a stacked figure (pedestal, ball, tilted ring, cube) 1.2 m away"
subject = ["pedestal", "ball", "ring", "cube"]

[background]
distance_mm = 2600
texture = { type = "stripes", period = 0.004, colors = ["#9a9486", "#7a7468"], resolution = 2048 }

[[object]]
name = "pedestal"
type = "cylinder"
radius_mm = 120
height_mm = 300
pose = { position_mm = [0, 150, 1200] }
texture = { type = "stripes", period = 0.008, angle_deg = 75, colors = ["#1e3c8c", "#e6e6dc"] }

[[object]]
name = "ball"
type = "sphere"
radius_mm = 115
pose = { position_mm = [0, -115, 1200], rotation_deg = [0, 20, 0] }
texture = { type = "checker", squares = [48, 24], colors = ["#c83c28", "#f5f0e6"] }

[[object]]
name = "ring"
type = "torus"
major_radius_mm = 175
minor_radius_mm = 35
pose = { position_mm = [0, -115, 1200], rotation_deg = [65, 0, 20] }
texture = { type = "text", text = "3D DISPLAY 0123456789 ", rows = 10, colors = ["#0a0a0a", "#e8d24a"] }

[[object]]
name = "cube"
type = "box"
size_mm = [95, 95, 95]
pose = { position_mm = [0, -290, 1200], rotation_deg = [35, 45, 0] }
texture = { type = "text", text = "Kinect v2 ", rows = 12, colors = ["#f0f0f0", "#2a6e32"] }
)toml";

constexpr std::string_view kMulti = R"toml(
name = "multi"
description = "Fig. 12, multiple objects: five textured objects from 0.85 to 1.5 m over a wavy floor"
subject = ["sphere", "box", "cylinder", "torus"]

[background]
distance_mm = 2500
texture = { type = "noise", seed = 5, feature_size = 0.03, colors = ["#857f72", "#4e4a42"], resolution = 1024 }

[[object]]
name = "sphere"
type = "sphere"
radius_mm = 110
pose = { position_mm = [-270, -30, 900] }
texture = { type = "stripes", period = 0.01, angle_deg = 20, colors = ["#1c5fa8", "#f4f1e8"] }

[[object]]
name = "box"
type = "box"
size_mm = [200, 200, 200]
pose = { position_mm = [0, 40, 1200], rotation_deg = [15, -30, 0] }
texture = { type = "text", text = "LENSLET 0123456789 ", rows = 24, colors = ["#101010", "#efe6cc"] }

[[object]]
name = "cylinder"
type = "cylinder"
radius_mm = 80
height_mm = 300
pose = { position_mm = [290, -10, 1450] }
texture = { type = "checker", squares = [40, 20], colors = ["#2f7d3a", "#ece8d8"] }

[[object]]
name = "torus"
type = "torus"
major_radius_mm = 90
minor_radius_mm = 28
pose = { position_mm = [130, -190, 1000], rotation_deg = [20, 40, 0] }
motion = { angular_velocity_deg_s = [0, 0, 30] }
texture = { type = "text", text = "integral imaging ", rows = 12, colors = ["#f5f5f5", "#8c1e2d"] }

[[object]]
name = "floor"
type = "heightfield"
width_mm = 1400
depth_mm = 1000
height_mm = 40
resolution = [280, 200]
waves = { wavelength_mm = [230, 170] }
pose = { position_mm = [0, 230, 1250] }
texture = { type = "checker", squares = [28, 20], colors = ["#6b5a3c", "#b8a27a"] }
)toml";

// The kiosk's own subject: a visitor's head and shoulders about 1 m from
// the unit, in front of the room (beyond the kiosk's 2 m far limit). Skin,
// hair and a checked shirt are procedural.
constexpr std::string_view kVisitor = R"toml(
name = "visitor"
description = "a visitor's head and shoulders 1 m in front of the kiosk, the room behind"
subject = ["head", "hair", "neck", "shoulders", "torso"]

[background]
distance_mm = 3200
texture = { type = "noise", seed = 5, feature_size = 0.03, colors = ["#b4ac9c", "#7c7466"], resolution = 1024 }

[[object]]
name = "head"
type = "sphere"
radius_mm = 92
pose = { position_mm = [0, -200, 1000], rotation_deg = [0, 0, 0] }
motion = { oscillation = { amplitude_mm = [12, 0, 0], frequency_hz = 0.25 } }
texture = { type = "noise", seed = 21, feature_size = 0.01, octaves = 3, colors = ["#e8b89a", "#c98f70"], resolution = 2048 }

[[object]]
name = "hair"
type = "sphere"
radius_mm = 96
pose = { position_mm = [0, -225, 1030] }
motion = { oscillation = { amplitude_mm = [12, 0, 0], frequency_hz = 0.25 } }
texture = { type = "noise", seed = 22, feature_size = 0.004, octaves = 2, colors = ["#3a2618", "#1c120a"], resolution = 2048 }

[[object]]
name = "left_eye"
type = "sphere"
radius_mm = 11
pose = { position_mm = [-32, -215, 916] }
motion = { oscillation = { amplitude_mm = [12, 0, 0], frequency_hz = 0.25 } }
texture = { type = "solid", color = "#2a1e18" }

[[object]]
name = "right_eye"
type = "sphere"
radius_mm = 11
pose = { position_mm = [32, -215, 916] }
motion = { oscillation = { amplitude_mm = [12, 0, 0], frequency_hz = 0.25 } }
texture = { type = "solid", color = "#2a1e18" }

[[object]]
name = "nose"
type = "sphere"
radius_mm = 17
pose = { position_mm = [0, -185, 910] }
motion = { oscillation = { amplitude_mm = [12, 0, 0], frequency_hz = 0.25 } }
texture = { type = "noise", seed = 23, feature_size = 0.05, colors = ["#dca88a", "#c48868"] }

[[object]]
name = "neck"
type = "cylinder"
radius_mm = 50
height_mm = 120
pose = { position_mm = [0, -70, 1020] }
texture = { type = "noise", seed = 24, feature_size = 0.02, colors = ["#dcaa8c", "#bd8566"] }

[[object]]
name = "shoulders"
type = "cylinder"
radius_mm = 75
height_mm = 400
pose = { position_mm = [0, 20, 1060], rotation_deg = [0, 0, 90] }
texture = { type = "checker", squares = [36, 12], colors = ["#284a7c", "#d8dce6"] }

[[object]]
name = "torso"
type = "cylinder"
radius_mm = 170
height_mm = 420
pose = { position_mm = [0, 250, 1080] }
texture = { type = "checker", squares = [48, 16], colors = ["#284a7c", "#d8dce6"] }
)toml";

struct Builtin {
  std::string_view name;
  std::string_view text;
};

constexpr std::array<Builtin, 4> kBuiltins = {
    {{"basic", kBasic}, {"complicated", kComplicated}, {"multi", kMulti}, {"visitor", kVisitor}}};

}  // namespace

std::string_view builtinSceneText(std::string_view name) {
  for (const Builtin& b : kBuiltins) {
    if (b.name == name) {
      return b.text;
    }
  }
  return {};
}

std::vector<std::string> paperSceneNames() {
  return {"basic", "complicated", "multi"};
}

std::vector<std::string> builtinSceneNames() {
  std::vector<std::string> names;
  for (const Builtin& b : kBuiltins) {
    names.emplace_back(b.name);
  }
  return names;
}

Result<SceneDescription> builtinScene(std::string_view name) {
  const std::string_view text = builtinSceneText(name);
  if (text.empty()) {
    std::string known;
    for (const Builtin& b : kBuiltins) {
      known += known.empty() ? "" : ", ";
      known += b.name;
    }
    return Error::configuration("unknown built-in scene '" + std::string(name) +
                                "' (known: " + known + ")");
  }
  return parseScene(text, "builtin:" + std::string(name), {});
}

}  // namespace lenslet::sim

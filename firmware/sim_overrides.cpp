#include "firmware/sim_overrides.h"

#include <algorithm>
#include <memory>
#include <system_error>
#include <vector>

#include "pipeline/core/shipped_files.h"

namespace lenslet::firmware {
namespace {

toml::table& subTable(toml::table& parent, std::string_view key) {
  if (!parent.contains(key) || !parent.get(key)->is_table()) {
    parent.insert_or_assign(key, toml::table{});
  }
  return *parent.get(key)->as_table();
}

void setIfAbsent(toml::table& t, std::string_view key, auto value) {
  if (!t.contains(key)) {
    t.insert_or_assign(key, value);
  }
}

// Chooses `backend`, whose table the document now has.
void useBackend(BackendChoice& choice, const std::string& backend) {
  choice.backend = backend;
  if (std::find(choice.tables.begin(), choice.tables.end(), backend) == choice.tables.end()) {
    choice.tables.push_back(backend);
  }
}

// --scene NAME: a path as given, else a scene file shipped with Lenslet
// (sim/scenes/NAME.toml, installed or in the source tree), else a built-in
// scene's name, which the simulated Kinect v2 resolves itself.
std::string resolveScene(const std::string& scene) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(scene, ec)) {
    return std::filesystem::absolute(scene).string();
  }
  if (auto file = findShipped(ShippedKind::Scenes, scene + ".toml");
      file && std::filesystem::is_regular_file(*file, ec)) {
    return file->string();
  }
  return scene;
}

}  // namespace

Result<UnitConfig> applySimOverrides(UnitConfig config, const SimOverrides& sim) {
  toml::table doc = config.document ? *config.document : toml::table{};
  ServiceSpec& s = config.service;

  toml::table& camera_sim = subTable(subTable(doc, "camera"), "sim");
  if (!camera_sim.contains("generator") || sim.scene) {
    camera_sim.insert_or_assign("generator", "kinect2");
    toml::table& kinect = subTable(camera_sim, "kinect2");
    const std::string configured = kinect["scene"].value_or(std::string("basic"));
    kinect.insert_or_assign("scene", sim.scene ? resolveScene(*sim.scene) : configured);
  }

  toml::table& display_sim = subTable(subTable(doc, "display"), "sim");
  setIfAbsent(display_sim, "width", int64_t{config.display.panel_width_px});
  setIfAbsent(display_sim, "height", int64_t{config.display.panel_height_px});

  toml::table& buttons_sim = subTable(subTable(doc, "buttons"), "sim");
  if (sim.button_script) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(*sim.button_script, ec)) {
      return Error{"--buttons: cannot read button script '" + sim.button_script->string() + "'"};
    }
    buttons_sim.erase("script");
    buttons_sim.insert_or_assign("script_file",
                                 std::filesystem::absolute(*sim.button_script).string());
  }
  if (!buttons_sim.contains("buttons")) {
    // Every button the actions name, so a script may press any of them.
    std::vector<std::string> names;
    for (const auto* list : {&s.on_press, &s.on_long_press}) {
      for (const ButtonBinding& b : *list) {
        if (std::find(names.begin(), names.end(), b.button) == names.end()) {
          names.push_back(b.button);
        }
      }
    }
    toml::array array;
    for (const auto& n : names) {
      array.push_back(n);
    }
    if (!array.empty()) {
      buttons_sim.insert_or_assign("buttons", std::move(array));
    }
  }

  for (BackendChoice* choice : {&s.camera, &s.display, &s.buttons}) {
    useBackend(*choice, "sim");
  }
  config.document = std::make_shared<const toml::table>(std::move(doc));
  return config;
}

UnitConfig withCameraBackend(UnitConfig config, const std::string& backend) {
  config.service.camera.backend = backend;
  return config;
}

}  // namespace lenslet::firmware

namespace lenslet::firmware {

UnitConfig withReplayFolder(UnitConfig config, const std::filesystem::path& folder) {
  toml::table doc = config.document ? *config.document : toml::table{};
  subTable(subTable(doc, "camera"), "replay")
      .insert_or_assign("folder", std::filesystem::absolute(folder).string());
  useBackend(config.service.camera, "replay");
  config.document = std::make_shared<const toml::table>(std::move(doc));
  return config;
}

}  // namespace lenslet::firmware

#include "firmware/devices.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "hal/backend_registry.h"

namespace lenslet::firmware {
namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) {
    out += (out.empty() ? "" : ", ") + n;
  }
  return out.empty() ? "none" : out;
}

hal::BackendContext contextFor(const UnitConfig& config, hal::Clock& clock, const char* device,
                               const std::string& backend) {
  hal::BackendContext ctx{clock, nullptr, {}, {}, {}};
  ctx.settings_source = config.source.empty() ? "built-in configuration" : config.source;
  ctx.settings_path = std::string(device) + "." + backend;
  if (config.document) {
    ctx.settings = config.document->at_path(ctx.settings_path).as_table();
  }
  ctx.base_dir = config.source.empty() ? std::filesystem::current_path()
                                       : std::filesystem::absolute(config.source).parent_path();
  return ctx;
}

Status checkTables(const BackendChoice& choice, const char* device,
                   const std::vector<std::string>& known, const std::string& source) {
  for (const std::string& table : choice.tables) {
    if (std::find(known.begin(), known.end(), table) == known.end()) {
      return Error::configuration(source + ": [" + device + "." + table + "]: no " + device +
                                  " backend '" + table + "'; backends: " + joined(known));
    }
  }
  if (std::find(known.begin(), known.end(), choice.backend) == known.end() &&
      choice.backend != "none") {
    return Error::configuration(source + ": " + device + ".backend = \"" + choice.backend +
                                "\": no such backend; backends: " + joined(known));
  }
  return Ok{};
}

}  // namespace

Result<Devices> createDevices(const UnitConfig& config, hal::Clock& clock) {
  const ServiceSpec& s = config.service;
  const std::string source = config.source.empty() ? "built-in configuration" : config.source;
  if (Status st = checkTables(s.camera, "camera", hal::cameraBackends(), source); !st) {
    return st.error();
  }
  if (Status st = checkTables(s.display, "display", hal::displayBackends(), source); !st) {
    return st.error();
  }
  auto buttons_known = hal::buttonBackends();
  if (Status st = checkTables(s.buttons, "buttons", buttons_known, source); !st) {
    return st.error();
  }
  Devices devices;
  auto display = hal::createDisplay(s.display.backend,
                                    contextFor(config, clock, "display", s.display.backend));
  if (!display) {
    return display.error().within("display");
  }
  devices.display = std::move(*display);
  auto camera =
      hal::createCamera(s.camera.backend, contextFor(config, clock, "camera", s.camera.backend));
  if (!camera) {
    return camera.error().within("camera");
  }
  devices.camera = std::move(*camera);
  if (s.buttons.backend != "none") {
    auto buttons = hal::createButtons(s.buttons.backend,
                                      contextFor(config, clock, "buttons", s.buttons.backend));
    if (!buttons) {
      return buttons.error().within("buttons");
    }
    devices.buttons = std::move(*buttons);
  }
  return devices;
}

}  // namespace lenslet::firmware

#include "firmware/devices.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "hal/backend_registry.h"

namespace lenslet::firmware {
namespace {

constexpr const char* kConfigErrorTag = "configuration: ";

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
      return Error{std::string(kConfigErrorTag) + source + ": [" + device + "." + table + "]: no " +
                   device + " backend '" + table + "'; backends: " + joined(known)};
    }
  }
  if (std::find(known.begin(), known.end(), choice.backend) == known.end() &&
      choice.backend != "none") {
    return Error{std::string(kConfigErrorTag) + source + ": " + device + ".backend = \"" +
                 choice.backend + "\": no such backend; backends: " + joined(known)};
  }
  return Ok{};
}

// A factory's error is a settings error (the message names the file) or a
// device error; SettingsReader's messages start with the source's name.
Error tagged(const char* device, const Error& error, const std::string& source) {
  const bool settings = error.message.rfind(source, 0) == 0;
  return Error{std::string(settings ? kConfigErrorTag : "") + device + ": " + error.message};
}

}  // namespace

bool isConfigurationError(const Error& error) {
  return error.message.rfind(kConfigErrorTag, 0) == 0;
}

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
    return tagged("display", display.error(), source);
  }
  devices.display = std::move(*display);
  auto camera =
      hal::createCamera(s.camera.backend, contextFor(config, clock, "camera", s.camera.backend));
  if (!camera) {
    return tagged("camera", camera.error(), source);
  }
  devices.camera = std::move(*camera);
  if (s.buttons.backend != "none") {
    auto buttons = hal::createButtons(s.buttons.backend,
                                      contextFor(config, clock, "buttons", s.buttons.backend));
    if (!buttons) {
      return tagged("buttons", buttons.error(), source);
    }
    devices.buttons = std::move(*buttons);
  }
  return devices;
}

}  // namespace lenslet::firmware

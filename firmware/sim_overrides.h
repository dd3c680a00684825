#pragma once
// `lensletd --sim`: the same service on the simulated HAL. Replaces the
// configuration's camera, display and buttons backends with "sim" and fills
// their tables from the command line, keeping whatever [camera.sim],
// [display.sim] and [buttons.sim] settings the file already gives.

#include <filesystem>
#include <optional>
#include <string>

#include "config/unit_config.h"
#include "pipeline/core/result.h"

namespace lenslet::firmware {

struct SimOverrides {
  std::optional<std::string> scene;                    // --scene: a sim world scene (name or file)
  std::optional<std::filesystem::path> button_script;  // --buttons: "<ms> press|release <name>"
};

// The camera is the simulated Kinect v2 (generator "kinect2") showing
// `scene` (default "basic") unless the file chose another generator; the
// panel is the configured panel size; the buttons are the names the actions
// use. Errors name the file that cannot be read.
Result<UnitConfig> applySimOverrides(UnitConfig config, const SimOverrides& sim);

// --camera NAME: only the camera backend.
UnitConfig withCameraBackend(UnitConfig config, const std::string& backend);

// --replay DIR: the replay camera playing the recording in DIR (made by
// `lenslet record`), keeping the file's other [camera.replay] settings.
UnitConfig withReplayFolder(UnitConfig config, const std::filesystem::path& folder);

}  // namespace lenslet::firmware

#pragma once
// The unit's configuration (config/lenslet.toml documents every key), and its
// strict loader: unknown keys, wrong types and out-of-range values are refused
// with the file, line, key and allowed range.

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "pipeline/core/result.h"
#include "pipeline/depth/temporal_depth_filter.h"
#include "pipeline/mesh/mesh_spec.h"
#include "pipeline/optics/display_spec.h"
#include "pipeline/optics/mapping_spec.h"
#include "pipeline/render/render_spec.h"

namespace lenslet {

struct DepthPreset {
  std::string name;
  double depth_mm = 43.0;  // z_c: where the subject's central plane is placed
};

// Which backend serves a device, by its registered name, and which backend
// tables ([camera.<name>]) the file gives; the chosen backend's factory
// reads its own table strictly (hal/backend_registry.h).
struct BackendChoice {
  std::string backend;
  std::vector<std::string> tables;
};

enum class UnitActionKind { SelectPreset, NextPreset, PreviousPreset, ToggleMethod, Freeze };

struct UnitAction {
  UnitActionKind kind = UnitActionKind::NextPreset;
  int preset = 0;  // SelectPreset: 0-based index into UnitConfig::presets
};

struct ButtonBinding {
  std::string button;  // a name the button backend knows
  UnitAction action;
};

// What the service (firmware/) needs beyond the optics: devices, buttons,
// health.
struct ServiceSpec {
  BackendChoice camera{"kinect2", {}};
  BackendChoice display{"kms", {}};
  BackendChoice buttons{"gpiod", {}};
  int camera_retry_initial_ms = 500;  // backoff after a failed (re)open, doubling
  int camera_retry_max_ms = 10000;
  bool mirror = false;       // show the subject as in a mirror (visitors see themselves)
  bool status_panel = true;  // draw the status panel beside the lens array
  std::vector<ButtonBinding> on_press{{"preset1", {UnitActionKind::SelectPreset, 0}},
                                      {"preset2", {UnitActionKind::SelectPreset, 1}},
                                      {"preset3", {UnitActionKind::SelectPreset, 2}},
                                      {"next", {UnitActionKind::NextPreset, 0}},
                                      {"mode", {UnitActionKind::ToggleMethod, 0}}};
  std::vector<ButtonBinding> on_long_press{{"next", {UnitActionKind::PreviousPreset, 0}},
                                           {"mode", {UnitActionKind::Freeze, 0}}};
  int watchdog_frame_age_ms = 2000;  // no watchdog ping once the newest frame is older
  int status_interval_ms = 1000;     // status panel and STATUS= refresh
};

struct UnitConfig {
  DisplaySpec display;
  MappingSpec mapping;
  ModelMethod method = ModelMethod::PolygonOutline;  // the kiosk's; the paper's is Polygon
  MeshSpec mesh;
  TemporalFilterSpec depth_filter;  // the live stream's depth, before meshing
  RenderSpec render;
  std::vector<DepthPreset> presets{{"near", 32.0}, {"middle", 43.0}, {"far", 53.0}};
  int start_preset = 1;  // 0-based index into presets (the file uses 1-based)
  ServiceSpec service;

  // The parsed file, for the backends' own tables, and its name; null and
  // empty for the built-in defaults.
  std::shared_ptr<const toml::table> document;
  std::string source;
};

// The paper's Table 1 set-up, identical to config/lenslet.toml.
UnitConfig defaultUnitConfig();

// Parses TOML text; source_name is used in messages (normally the path).
Result<UnitConfig> parseUnitConfig(std::string_view toml_text, const std::string& source_name);
Result<UnitConfig> loadUnitConfig(const std::filesystem::path& path);

}  // namespace lenslet

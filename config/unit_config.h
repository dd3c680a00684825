#pragma once
// The unit's configuration (config/lenslet.toml documents every key), and its
// strict loader: unknown keys, wrong types and out-of-range values are refused
// with the file, line, key and allowed range.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/result.h"
#include "pipeline/mesh/mesh_spec.h"
#include "pipeline/optics/display_spec.h"
#include "pipeline/optics/mapping_spec.h"
#include "pipeline/render/render_spec.h"

namespace lenslet {

struct DepthPreset {
  std::string name;
  double depth_mm = 43.0;  // z_c: where the subject's central plane is placed
};

struct UnitConfig {
  DisplaySpec display;
  MappingSpec mapping;
  ModelMethod method = ModelMethod::Polygon;
  MeshSpec mesh;
  RenderSpec render;
  std::vector<DepthPreset> presets{{"near", 32.0}, {"middle", 43.0}, {"far", 53.0}};
  int start_preset = 1;  // 0-based index into presets (the file uses 1-based)
};

// The paper's Table 1 set-up, identical to config/lenslet.toml.
UnitConfig defaultUnitConfig();

// Parses TOML text; source_name is used in messages (normally the path).
Result<UnitConfig> parseUnitConfig(std::string_view toml_text, const std::string& source_name);
Result<UnitConfig> loadUnitConfig(const std::filesystem::path& path);

}  // namespace lenslet

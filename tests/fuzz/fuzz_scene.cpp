// Scene files (sim/world/scene_description.h) from arbitrary text. Files the
// scene names are looked up in a folder that does not exist, so only the
// scene text itself is fuzzed here (the mesh and image readers have targets
// of their own).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>

#include "sim/world/scene_description.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::filesystem::path base = "/nonexistent/lenslet-fuzz";
  const lenslet::Result<lenslet::sim::SceneDescription> scene =
      lenslet::sim::parseScene(text, "fuzz.toml", base);
  (void)scene.ok();
  return 0;
}

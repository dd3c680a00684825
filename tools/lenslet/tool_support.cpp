#include "tools/lenslet/tool_support.h"

#include <cstdio>

namespace lenslet::tool {

void reportError(const std::string& command, const std::string& message) {
  fmt::print(stderr, "lenslet {}: {}\n", command, message);
}

Result<UnitConfig> loadConfigOrDefaults(const std::string& path) {
  if (path.empty()) {
    return defaultUnitConfig();
  }
  return loadUnitConfig(path);
}

}  // namespace lenslet::tool

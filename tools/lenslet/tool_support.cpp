#include "tools/lenslet/tool_support.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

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

Status checkOutputPath(const std::string& path, const std::string& option) {
  if (path.empty()) {
    return Ok{};
  }
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (fs::is_directory(target, ec)) {
    return Error::io(fmt::format("{} {}: is a folder; give a file name", option, path));
  }
  const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  if (!fs::is_directory(parent, ec)) {
    return Error::io(
        fmt::format("{} {}: the folder {} does not exist", option, path, parent.string()));
  }
  return Ok{};
}

CLI::Validator finiteNumber(double lo, double hi, bool allow_zero) {
  const std::string description =
      fmt::format("FINITE in [{} - {}]{}", lo, hi, allow_zero ? "" : ", not 0");
  return CLI::Validator(
      [lo, hi, allow_zero](std::string& text) -> std::string {
        double value = 0;
        try {
          size_t used = 0;
          value = std::stod(text, &used);
          if (used != text.size()) {
            return "not a number: " + text;
          }
        } catch (const std::exception&) {
          return "not a number: " + text;
        }
        if (!std::isfinite(value) || value < lo || value > hi) {
          return fmt::format("value {} not in range [{} - {}]", text, lo, hi);
        }
        if (!allow_zero && value == 0.0) {
          return "value 0 is not allowed";
        }
        return {};
      },
      description);
}

}  // namespace lenslet::tool

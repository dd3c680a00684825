#pragma once
// Small helpers shared by the subcommands: loading the configuration and
// reporting errors the same way everywhere.

#include <optional>
#include <string>

#include <fmt/core.h>

#include "config/unit_config.h"

namespace lenslet::tool {

// Prints "lenslet <command>: <message>" to stderr.
void reportError(const std::string& command, const std::string& message);

// The configuration from `path`, or the built-in defaults when empty.
Result<UnitConfig> loadConfigOrDefaults(const std::string& path);

}  // namespace lenslet::tool

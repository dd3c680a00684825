#pragma once
// Small helpers shared by the subcommands: loading the configuration and
// reporting errors the same way everywhere.

#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "config/unit_config.h"

namespace lenslet::tool {

// Prints "lenslet <command>: <message>" to stderr.
void reportError(const std::string& command, const std::string& message);

// The configuration from `path`, or the built-in defaults when empty.
Result<UnitConfig> loadConfigOrDefaults(const std::string& path);

// Checks before any work that an output file can be created: its folder
// exists and the path is not a folder. Empty paths (option not given) pass.
Status checkOutputPath(const std::string& path, const std::string& option);

// A CLI11 check for a finite number in [lo, hi] (CLI::Range lets NaN through),
// optionally refusing zero.
CLI::Validator finiteNumber(double lo, double hi, bool allow_zero = true);

}  // namespace lenslet::tool

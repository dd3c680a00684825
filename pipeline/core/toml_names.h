#pragma once
// Shared wording of the strict TOML readers' messages (configuration, camera
// files, scenes, backend settings), so that every file names types and keys
// the same way.

#include <string>
#include <string_view>

#include <toml++/toml.h>

namespace lenslet {

// "an integer", "a table", ...; "nothing" for a missing value.
std::string_view tomlTypeName(toml::node_type type);
// The same without the article: "integer", "table", ...
std::string_view tomlBareTypeName(toml::node_type type);
// "prefix.key", or "key" for an empty prefix.
std::string joinTomlKey(std::string_view prefix, std::string_view key);

}  // namespace lenslet

#pragma once
// What the strict TOML readers (configuration, camera files, scenes, backend
// settings) share: parsing a document with one form of syntax error, and the
// wording of types and keys in their messages.

#include <string>
#include <string_view>

#include <toml++/toml.h>

#include "pipeline/core/result.h"

namespace lenslet {

// The document's root table, or "<source>:<line>:<column>: TOML syntax
// error: <description>".
Result<toml::table> parseTomlDocument(std::string_view text, const std::string& source_name);

// "an integer", "a table", ...; "nothing" for a missing value.
std::string_view tomlTypeName(toml::node_type type);
// The same without the article: "integer", "table", ...
std::string_view tomlBareTypeName(toml::node_type type);
// "prefix.key", or "key" for an empty prefix.
std::string joinTomlKey(std::string_view prefix, std::string_view key);

}  // namespace lenslet

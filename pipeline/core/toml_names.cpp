#include "pipeline/core/toml_names.h"

namespace lenslet {

std::string_view tomlTypeName(toml::node_type type) {
  switch (type) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

std::string_view tomlBareTypeName(toml::node_type type) {
  const std::string_view name = tomlTypeName(type);
  const size_t space = name.find(' ');
  return space == std::string_view::npos ? name : name.substr(space + 1);
}

std::string joinTomlKey(std::string_view prefix, std::string_view key) {
  std::string joined(prefix);
  if (!joined.empty()) {
    joined += '.';
  }
  joined += key;
  return joined;
}

}  // namespace lenslet

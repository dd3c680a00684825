#include "pipeline/core/toml_names.h"

#include <fmt/format.h>

#include "pipeline/core/toml_text_guard.h"

namespace lenslet {

Result<toml::table> parseTomlDocument(std::string_view text, const std::string& source_name) {
  if (Status guarded = checkTomlText(text, source_name); !guarded) {
    return guarded.error();  // before toml++ sees text it may mishandle
  }
  auto syntaxError = [&](const toml::parse_error& e) {
    return Error::configuration(fmt::format("{}:{}:{}: TOML syntax error: {}", source_name,
                                            e.source().begin.line, e.source().begin.column,
                                            e.description()));
  };
#if TOML_EXCEPTIONS
  try {
    return toml::parse(text, std::string_view{source_name});
  } catch (const toml::parse_error& e) {
    return syntaxError(e);
  }
#else
  toml::parse_result parsed = toml::parse(text, std::string_view{source_name});
  if (!parsed) {
    return syntaxError(parsed.error());
  }
  return std::move(parsed).table();
#endif
}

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

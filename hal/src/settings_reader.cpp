#include "hal/settings_reader.h"

#include <array>
#include <charconv>
#include <cmath>
#include <utility>

#include "hal/backend_registry.h"
#include "pipeline/core/toml_names.h"

namespace lenslet::hal {
namespace {

std::string typeName(const toml::node& node) {
  return std::string(tomlTypeName(node.type()));
}

std::string formatNumber(double v) {
  std::array<char, 32> buf{};
  const auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 10);
  return std::string(buf.data(), res.ptr);
}

uint32_t lineOfNode(const toml::node& node) {
  return node.source().begin.line;
}

}  // namespace

SettingsReader::SettingsReader(const BackendContext& ctx)
    : SettingsReader(ctx.settings, ctx.settings_source, ctx.settings_path) {}

SettingsReader::SettingsReader(const toml::table* table, std::string source, std::string path)
    : SettingsReader(table,
                     std::make_shared<State>(
                         State{source.empty() ? "<settings>" : std::move(source), std::nullopt}),
                     std::move(path), table ? lineOfNode(*table) : 0) {}

SettingsReader::SettingsReader(const toml::table* table, std::shared_ptr<State> state,
                               std::string path, uint32_t line)
    : table_(table), state_(std::move(state)), path_(std::move(path)), line_(line) {}

std::string SettingsReader::dotted(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool SettingsReader::has(std::string_view key) const {
  return table_ != nullptr && table_->contains(key);
}

uint32_t SettingsReader::lineOf(std::string_view key) const {
  if (table_ != nullptr) {
    if (const toml::node* node = table_->get(key)) {
      return lineOfNode(*node);
    }
  }
  return line_;
}

void SettingsReader::failAt(uint32_t line, const std::string& dotted_key,
                            const std::string& message) {
  if (state_->error) {
    return;
  }
  // Built by appending: GCC 12 warns falsely (-Wrestrict) on a chain of +.
  std::string text = state_->source;
  if (line > 0) {
    text.append(":").append(std::to_string(line));
  }
  text.append(": ");
  if (!dotted_key.empty()) {
    text.append(dotted_key).append(": ");
  }
  text.append(message);
  state_->error = Error::configuration(std::move(text));
}

void SettingsReader::fail(std::string_view key, const std::string& message) {
  failAt(lineOf(key), dotted(key), message);
}

void SettingsReader::failTable(const std::string& message) {
  failAt(line_, path_, message);
}

const toml::node* SettingsReader::take(std::string_view key) {
  if (table_ == nullptr || failed()) {
    return nullptr;
  }
  const toml::node* node = table_->get(key);
  if (node != nullptr) {
    consumed_.emplace(key);
  }
  return node;
}

void SettingsReader::integer(std::string_view key, int64_t lo, int64_t hi, int64_t& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return;
  }
  const std::string range = std::to_string(lo) + " .. " + std::to_string(hi);
  const auto* value = node->as_integer();
  if (value == nullptr) {
    return fail(key, "must be an integer in " + range + ", not " + typeName(*node));
  }
  if (value->get() < lo || value->get() > hi) {
    return fail(key, "must be an integer in " + range + ", not " + std::to_string(value->get()));
  }
  out = value->get();
}

void SettingsReader::integer(std::string_view key, int lo, int hi, int& out) {
  int64_t v = out;
  integer(key, int64_t{lo}, int64_t{hi}, v);
  out = static_cast<int>(v);
}

void SettingsReader::number(std::string_view key, double lo, double hi, double& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return;
  }
  const std::string range = formatNumber(lo) + " .. " + formatNumber(hi);
  std::optional<double> x;
  if (const auto* f = node->as_floating_point()) {
    x = f->get();
  } else if (const auto* i = node->as_integer()) {
    x = static_cast<double>(i->get());
  }
  if (!x) {
    return fail(key, "must be a number in " + range + ", not " + typeName(*node));
  }
  if (!(*x >= lo && *x <= hi)) {  // NaN is out of range too
    return fail(key, "must be a number in " + range + ", not " + formatNumber(*x));
  }
  out = *x;
}

void SettingsReader::boolean(std::string_view key, bool& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return;
  }
  const auto* value = node->as_boolean();
  if (value == nullptr) {
    return fail(key, "must be true or false, not " + typeName(*node));
  }
  out = value->get();
}

void SettingsReader::text(std::string_view key, std::string& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return;
  }
  const auto* value = node->as_string();
  if (value == nullptr) {
    return fail(key, "must be a string, not " + typeName(*node));
  }
  out = value->get();
}

void SettingsReader::oneOf(std::string_view key, std::initializer_list<std::string_view> choices,
                           std::string& out) {
  std::string value = out;
  const bool was_failed = failed();
  text(key, value);
  if (failed() || was_failed || !has(key)) {
    return;
  }
  std::string list;
  for (const std::string_view choice : choices) {
    if (choice == value) {
      out = value;
      return;
    }
    list += (list.empty() ? "" : ", ") + std::string(choice);
  }
  fail(key, "must be one of " + list + ", not '" + value + "'");
}

void SettingsReader::strings(std::string_view key, std::vector<std::string>& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return;
  }
  const auto* array = node->as_array();
  if (array == nullptr) {
    return fail(key, "must be an array of strings, not " + typeName(*node));
  }
  std::vector<std::string> values;
  for (size_t i = 0; i < array->size(); ++i) {
    const auto* s = (*array)[i].as_string();
    if (s == nullptr) {
      return failAt(lineOfNode((*array)[i]), dotted(key) + "[" + std::to_string(i) + "]",
                    "must be a string, not " + typeName((*array)[i]));
    }
    values.push_back(s->get());
  }
  out = std::move(values);
}

void SettingsReader::tables(std::string_view key,
                            const std::function<void(SettingsReader&)>& each) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return;
  }
  const auto* array = node->as_array();
  if (array == nullptr) {
    return fail(key, "must be an array of tables, not " + typeName(*node));
  }
  for (size_t i = 0; i < array->size() && !failed(); ++i) {
    const std::string element = dotted(key) + "[" + std::to_string(i) + "]";
    const auto* t = (*array)[i].as_table();
    if (t == nullptr) {
      return failAt(lineOfNode((*array)[i]), element,
                    "must be a table, not " + typeName((*array)[i]));
    }
    SettingsReader reader(t, state_, element, lineOfNode(*t));
    each(reader);
    [[maybe_unused]] const Status status = reader.finish();
  }
}

const toml::table* SettingsReader::table(std::string_view key) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return nullptr;
  }
  const auto* t = node->as_table();
  if (t == nullptr) {
    fail(key, "must be a table, not " + typeName(*node));
  }
  return t;
}

SettingsReader SettingsReader::child(const toml::table* table, std::string_view key) const {
  return SettingsReader(table, state_, dotted(key), table ? lineOfNode(*table) : line_);
}

Status SettingsReader::finish() {
  if (table_ != nullptr && !failed()) {
    // The first unknown key in the file (the table itself is sorted by name).
    const toml::key* unknown = nullptr;
    uint32_t unknown_line = 0;
    for (const auto& [key, node] : *table_) {
      if (consumed_.find(key.str()) == consumed_.end() &&
          (unknown == nullptr || lineOfNode(node) < unknown_line)) {
        unknown = &key;
        unknown_line = lineOfNode(node);
      }
    }
    if (unknown != nullptr) {
      failAt(unknown_line, dotted(unknown->str()), "unknown key");
    }
  }
  if (state_->error) {
    return *state_->error;
  }
  return Ok{};
}

}  // namespace lenslet::hal

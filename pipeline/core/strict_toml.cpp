#include "pipeline/core/strict_toml.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <system_error>
#include <utility>

#include "pipeline/core/toml_names.h"

namespace lenslet {

struct TomlReader::State {
  std::string source;
  std::optional<Error> error;
  std::map<std::string, Read, std::less<>> reads;  // every key read, by full name
};

namespace {

// Elements shown of a long array before "...".
constexpr size_t kShownElements = 12;

}  // namespace

std::string formatTomlNumber(double v) {
  std::array<char, 64> buf{};
  const double mag = std::fabs(v);
  const bool fixed = std::isfinite(v) && (mag == 0.0 || (mag >= 1e-6 && mag < 1e15));
  const auto res =
      fixed ? std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed)
            : std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

std::string formatTomlRange(double lo, double hi, std::string_view unit) {
  std::string s = formatTomlNumber(lo);
  s.append(" .. ").append(formatTomlNumber(hi));
  if (!unit.empty()) {
    s.append(" (").append(unit).append(")");
  }
  return s;
}

std::string formatTomlValue(const toml::node& node) {
  if (const auto* i = node.as_integer()) {
    return std::to_string(i->get());
  }
  if (const auto* f = node.as_floating_point()) {
    std::string s = formatTomlNumber(f->get());
    if (s.find_first_of(".eninf") == std::string::npos) {
      s += ".0";  // a float as TOML writes it, not to be read as an integer
    }
    return s;
  }
  if (const auto* b = node.as_boolean()) {
    return b->get() ? "true" : "false";
  }
  if (const auto* a = node.as_array()) {
    std::string s = "[";
    for (size_t k = 0; k < a->size(); ++k) {
      if (k == kShownElements) {
        s += ", ...";
        break;
      }
      s.append(k == 0 ? "" : ", ").append(formatTomlValue(*a->get(k)));
    }
    return s + "]";
  }
  if (node.is_table()) {
    return "{...}";
  }
  if (const auto* text = node.as_string()) {
    // A basic string, as TOML writes it.
    std::string q = "\"";
    for (const char c : text->get()) {
      switch (c) {
        case '"':
          q += "\\\"";
          break;
        case '\\':
          q += "\\\\";
          break;
        case '\n':
          q += "\\n";
          break;
        case '\t':
          q += "\\t";
          break;
        case '\r':
          q += "\\r";
          break;
        default:
          if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
            std::array<char, 8> buf{};
            std::snprintf(buf.data(), buf.size(), "\\u%04X", static_cast<unsigned>(c));
            q += buf.data();
          } else {
            q += c;
          }
      }
    }
    return q + "\"";
  }
  std::ostringstream os;  // dates and times
  node.visit([&](const auto& v) { os << v; });
  return os.str();
}

namespace {

std::string typeOfNode(const toml::node& node) {
  return std::string(tomlTypeName(node.type()));
}

std::string quotedList(const std::vector<std::string_view>& names) {
  std::string s;
  for (const std::string_view name : names) {
    s.append(s.empty() ? "\"" : ", \"").append(name).append("\"");
  }
  return s;
}

// "0.1 .. 50 (mm)", ">= 0", "> 0 and <= 1", "any finite number".
std::string rangeText(double lo, double hi, std::string_view unit, bool above_lo = false) {
  std::string s;
  const bool has_lo = std::isfinite(lo);
  const bool has_hi = std::isfinite(hi);
  if (above_lo) {
    s = "> " + formatTomlNumber(lo);
    if (has_hi) {
      s.append(" and <= ").append(formatTomlNumber(hi));
    }
  } else if (has_lo && has_hi) {
    s = formatTomlNumber(lo) + " .. " + formatTomlNumber(hi);
  } else if (has_lo) {
    s = ">= " + formatTomlNumber(lo);
  } else if (has_hi) {
    s = "<= " + formatTomlNumber(hi);
  } else {
    s = "any finite number";
  }
  if (!unit.empty()) {
    s.append(" (").append(unit).append(")");
  }
  return s;
}

// "a number in 0.1 .. 50 (mm)", "a number > 0", "a finite number".
std::string numberText(double lo, double hi, std::string_view unit, bool above_lo = false) {
  if (!above_lo && !std::isfinite(lo) && !std::isfinite(hi)) {
    return unit.empty() ? "a finite number" : "a finite number (" + std::string(unit) + ")";
  }
  const bool between = !above_lo && std::isfinite(lo) && std::isfinite(hi);
  return (between ? "a number in " : "a number ") + rangeText(lo, hi, unit, above_lo);
}

// Integer bounds as integers (INT64_MAX does not survive a double).
std::string integerRange(int64_t lo, int64_t hi, std::string_view unit) {
  std::string s = std::to_string(lo) + " .. " + std::to_string(hi);
  if (!unit.empty()) {
    s.append(" (").append(unit).append(")");
  }
  return s;
}

std::string element(const std::string& dotted_key, size_t index0) {
  return dotted_key + "[" + std::to_string(index0 + 1) + "]";  // indices count from 1
}

}  // namespace

TomlReader::TomlReader(const toml::table* table, std::string source, std::string path)
    : TomlReader(
          table, std::make_shared<State>(), std::move(path),
          table ? Position{table->source().begin.line, table->source().begin.column} : Position{}) {
  state_->source = source.empty() ? "<settings>" : std::move(source);
}

TomlReader::TomlReader(const toml::table* table, std::shared_ptr<State> state, std::string path,
                       Position position)
    : table_(table), state_(std::move(state)), path_(std::move(path)), position_(position) {}

const std::string& TomlReader::source() const {
  return state_->source;
}

std::string TomlReader::dotted(std::string_view key) const {
  if (array_ != nullptr) {
    return path_ + "[" + std::string(key) + "]";
  }
  return joinTomlKey(path_, key);
}

const toml::node* TomlReader::lookup(std::string_view key) const {
  if (array_ != nullptr) {
    size_t index = 0;
    const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), index);
    if (ec != std::errc() || end != key.data() + key.size() || index < 1) {
      return nullptr;
    }
    return array_->get(index - 1);
  }
  return table_ ? table_->get(key) : nullptr;
}

TomlReader TomlReader::array(std::string_view key, size_t min_size, size_t max_size,
                             std::string_view allowed) {
  const toml::node* node = take(key);
  const toml::array* a = node ? node->as_array() : nullptr;
  if (node != nullptr && a == nullptr) {
    failType(*node, dotted(key), allowed);
  } else if (a != nullptr && (a->size() < min_size || a->size() > max_size)) {
    failNode(*node, dotted(key),
             "wrong length (" + std::to_string(a->size()) + " elements); allowed " +
                 std::string(allowed));
    a = nullptr;
  }
  TomlReader reader(nullptr, state_, dotted(key),
                    a ? Position{a->source().begin.line, a->source().begin.column} : position_);
  reader.array_ = failed() ? nullptr : a;
  return reader;
}

void TomlReader::failType(std::string_view key, std::string_view allowed) {
  if (const toml::node* node = lookup(key)) {
    failType(*node, dotted(key), allowed);
  }
}

bool TomlReader::has(std::string_view key) const {
  return lookup(key) != nullptr;
}

uint32_t TomlReader::lineOf(std::string_view key) const {
  const toml::node* node = lookup(key);
  return node ? node->source().begin.line : 0;
}

toml::node_type TomlReader::typeOf(std::string_view key) const {
  const toml::node* node = lookup(key);
  return node ? node->type() : toml::node_type::none;
}

bool TomlReader::failed() const {
  return state_->error.has_value();
}

Status TomlReader::status() const {
  if (state_->error) {
    return *state_->error;
  }
  return Ok{};
}

void TomlReader::record(Position position, const std::string& dotted_key, const std::string& value,
                        std::string_view problem) {
  if (state_->error) {
    return;
  }
  // Built by appending: GCC 12 warns falsely (-Wrestrict) on a chain of +.
  std::string text = state_->source;
  if (position.line > 0) {
    text.append(":").append(std::to_string(position.line));
    text.append(":").append(std::to_string(std::max<uint32_t>(position.column, 1)));
  }
  text.append(": ");
  if (!dotted_key.empty()) {
    text.append(dotted_key);
    if (!value.empty()) {
      text.append(" = ").append(value);
    }
    text.append(": ");
  }
  text.append(problem);
  state_->error = Error::configuration(std::move(text));
}

void TomlReader::failNode(const toml::node& node, const std::string& dotted_key,
                          std::string_view problem) {
  const toml::source_region& where = node.source();
  record({where.begin.line, where.begin.column}, dotted_key,
         node.is_table() ? std::string() : formatTomlValue(node), problem);
}

void TomlReader::failType(const toml::node& node, const std::string& dotted_key,
                          std::string_view allowed) {
  std::string problem = "wrong type (" + typeOfNode(node) + "); allowed ";
  problem.append(allowed);
  failNode(node, dotted_key, problem);
}

void TomlReader::fail(std::string_view key, std::string_view problem) {
  const toml::node* node = lookup(key);
  if (node == nullptr) {
    return record(position_, dotted(key), {}, problem);
  }
  failNode(*node, dotted(key), problem);
}

void TomlReader::failTable(std::string_view problem) {
  record(position_, path_, {}, problem);
}

void TomlReader::failAtFirstOf(std::initializer_list<std::string_view> dotted_keys,
                               std::string_view problem) {
  for (const std::string_view key : dotted_keys) {
    const auto it = state_->reads.find(key);
    if (it != state_->reads.end()) {
      return record(it->second.position, it->first, it->second.value, problem);
    }
  }
  record({}, {}, {}, problem);
}

const toml::node* TomlReader::take(std::string_view key) {
  if (std::find(known_.begin(), known_.end(), key) == known_.end()) {
    known_.emplace_back(key);
  }
  if (failed()) {
    return nullptr;
  }
  const toml::node* node = lookup(key);
  if (node != nullptr) {
    state_->reads[dotted(key)] = Read{{node->source().begin.line, node->source().begin.column},
                                      node->is_table() ? std::string() : formatTomlValue(*node)};
  }
  return node;
}

void TomlReader::skip(std::string_view key) {
  take(key);
}

std::vector<std::string> TomlReader::keys() const {
  std::vector<std::pair<std::pair<uint32_t, uint32_t>, std::string>> found;
  if (array_ != nullptr) {
    std::vector<std::string> names;
    for (size_t k = 0; k < array_->size(); ++k) {
      names.push_back(std::to_string(k + 1));
    }
    return names;
  }
  if (table_ != nullptr) {
    for (const auto& [k, node] : *table_) {
      found.push_back({{k.source().begin.line, k.source().begin.column}, std::string(k.str())});
    }
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> names;
  for (auto& [where, name] : found) {
    names.push_back(std::move(name));
  }
  return names;
}

std::optional<int64_t> TomlReader::integer(std::string_view key, int64_t lo, int64_t hi,
                                           std::string_view unit) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return std::nullopt;
  }
  const std::string range = integerRange(lo, hi, unit);
  const auto* v = node->as_integer();
  if (v == nullptr) {
    failType(*node, dotted(key), "an integer in " + range);
    return std::nullopt;
  }
  if (v->get() < lo || v->get() > hi) {
    failNode(*node, dotted(key), "out of range; allowed " + range);
    return std::nullopt;
  }
  return v->get();
}

std::optional<double> TomlReader::number(std::string_view key, double lo, double hi,
                                         std::string_view unit, bool above_lo) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return std::nullopt;
  }
  std::optional<double> x;
  if (const auto* f = node->as_floating_point()) {
    x = f->get();
  } else if (const auto* i = node->as_integer()) {
    x = static_cast<double>(i->get());
  }
  if (!x) {
    failType(*node, dotted(key), numberText(lo, hi, unit, above_lo));
    return std::nullopt;
  }
  // Written so that NaN is out of range too.
  if (!std::isfinite(*x) || !((above_lo ? *x > lo : *x >= lo) && *x <= hi)) {
    failNode(*node, dotted(key), "out of range; allowed " + rangeText(lo, hi, unit, above_lo));
    return std::nullopt;
  }
  return x;
}

bool TomlReader::getPositive(std::string_view key, double& out, double hi, std::string_view unit) {
  const std::optional<double> v = number(key, 0.0, hi, unit, true);
  if (v) {
    out = *v;
  }
  return v.has_value();
}

bool TomlReader::get(std::string_view key, bool& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return false;
  }
  const auto* v = node->as_boolean();
  if (v == nullptr) {
    failType(*node, dotted(key), "true or false");
    return false;
  }
  out = v->get();
  return true;
}

bool TomlReader::get(std::string_view key, std::string& out, TomlEmpty empty) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return false;
  }
  const auto* v = node->as_string();
  if (v == nullptr) {
    failType(*node, dotted(key), empty == TomlEmpty::Refused ? "a non-empty string" : "a string");
    return false;
  }
  if (empty == TomlEmpty::Refused && v->get().empty()) {
    failNode(*node, dotted(key), "must not be empty");
    return false;
  }
  out = v->get();
  return true;
}

std::optional<size_t> TomlReader::choose(std::string_view key,
                                         const std::vector<std::string_view>& names) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return std::nullopt;
  }
  const auto* v = node->as_string();
  if (v == nullptr) {
    failType(*node, dotted(key), "a string, one of " + quotedList(names));
    return std::nullopt;
  }
  const auto it = std::find(names.begin(), names.end(), v->get());
  if (it == names.end()) {
    failNode(*node, dotted(key), "not a choice; allowed " + quotedList(names));
    return std::nullopt;
  }
  return static_cast<size_t>(it - names.begin());
}

bool TomlReader::choice(std::string_view key, std::initializer_list<std::string_view> choices,
                        std::string& out) {
  const std::vector<std::string_view> names(choices);
  const std::optional<size_t> index = choose(key, names);
  if (index) {
    out = std::string(names[*index]);
  }
  return index.has_value();
}

std::optional<std::vector<double>> TomlReader::numbers(std::string_view key, size_t min_size,
                                                       size_t max_size, double lo, double hi,
                                                       std::string_view unit, bool integral,
                                                       bool above_lo) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return std::nullopt;
  }
  const std::string range = rangeText(lo, hi, unit, above_lo);
  const std::string count = min_size == max_size
                                ? std::to_string(min_size)
                                : std::to_string(min_size) + " to " + std::to_string(max_size);
  const bool bounded = above_lo || std::isfinite(lo) || std::isfinite(hi);
  const std::string allowed =
      "an array of " + count + (integral ? " integers" : " numbers") +
      (bounded ? (!above_lo && std::isfinite(lo) && std::isfinite(hi) ? ", each in " : ", each ") +
                     range
               : std::string());
  const toml::array* a = node->as_array();
  if (a == nullptr) {
    failType(*node, dotted(key), allowed);
    return std::nullopt;
  }
  if (a->size() < min_size || a->size() > max_size) {
    failNode(*node, dotted(key),
             "wrong length (" + std::to_string(a->size()) + " elements); allowed " + allowed);
    return std::nullopt;
  }
  std::vector<double> values;
  for (size_t k = 0; k < a->size(); ++k) {
    const toml::node& e = *a->get(k);
    std::optional<double> x;
    if (const auto* i = e.as_integer()) {
      x = static_cast<double>(i->get());
    } else if (const auto* f = e.as_floating_point(); f != nullptr && !integral) {
      x = f->get();
    }
    if (!x) {
      failType(e, element(dotted(key), k),
               integral ? "an integer in " + range : numberText(lo, hi, unit, above_lo));
      return std::nullopt;
    }
    if (!std::isfinite(*x) || !((above_lo ? *x > lo : *x >= lo) && *x <= hi)) {
      failNode(e, element(dotted(key), k), "out of range; allowed " + range);
      return std::nullopt;
    }
    values.push_back(*x);
  }
  return values;
}

bool TomlReader::get(std::string_view key, std::vector<std::string>& out) {
  const toml::node* node = take(key);
  if (node == nullptr) {
    return false;
  }
  const toml::array* a = node->as_array();
  if (a == nullptr) {
    failType(*node, dotted(key), "an array of strings");
    return false;
  }
  std::vector<std::string> values;
  for (size_t k = 0; k < a->size(); ++k) {
    const auto* s = a->get(k)->as_string();
    if (s == nullptr) {
      failType(*a->get(k), element(dotted(key), k), "a string");
      return false;
    }
    values.push_back(s->get());
  }
  out = std::move(values);
  return true;
}

TomlReader TomlReader::table(std::string_view key) {
  const toml::node* node = take(key);
  const toml::table* t = node ? node->as_table() : nullptr;
  if (node != nullptr && t == nullptr) {
    failType(*node, dotted(key), "a table");
  }
  const Position position =
      t ? Position{t->source().begin.line, t->source().begin.column} : position_;
  return TomlReader(t, state_, dotted(key), position);
}

TomlReader TomlReader::child(const toml::table* table, std::string_view key) const {
  const Position position =
      table ? Position{table->source().begin.line, table->source().begin.column} : position_;
  return TomlReader(table, state_, dotted(key), position);
}

std::vector<TomlReader> TomlReader::tables(std::string_view key) {
  std::vector<TomlReader> readers;
  const toml::node* node = take(key);
  if (node == nullptr) {
    return readers;
  }
  const toml::array* a = node->as_array();
  if (a == nullptr || (!a->empty() && !a->is_array_of_tables())) {
    failType(*node, dotted(key), "an array of tables ([[" + dotted(key) + "]])");
    return readers;
  }
  for (size_t k = 0; k < a->size(); ++k) {
    const toml::table* t = a->get(k)->as_table();
    readers.push_back(TomlReader(t, state_, element(dotted(key), k),
                                 {t->source().begin.line, t->source().begin.column}));
  }
  return readers;
}

bool TomlReader::require(std::string_view key, std::string_view hint) {
  if (std::find(known_.begin(), known_.end(), key) == known_.end()) {
    known_.emplace_back(key);
  }
  if (has(key) || !present() || failed()) {
    return has(key);
  }
  std::string problem = "missing";
  if (!hint.empty()) {
    problem.append(" (").append(hint).append(")");
  }
  record(position_, dotted(key), {}, problem);
  return false;
}

bool TomlReader::need(std::string_view key, std::string_view hint) {
  if (std::find(known_.begin(), known_.end(), key) == known_.end()) {
    known_.emplace_back(key);
  }
  needed_.emplace_back(key, hint);
  return has(key);
}

std::string TomlReader::knownList() const {
  std::string list;
  for (const std::string& k : known_) {
    list.append(list.empty() ? "" : ", ").append(k);
  }
  return list.empty() ? "none" : list;
}

Status TomlReader::finish() {
  if (table_ != nullptr && !failed()) {
    const toml::key* unknown = nullptr;
    const toml::node* unknown_node = nullptr;
    for (const auto& [k, node] : *table_) {
      const bool known = std::find(known_.begin(), known_.end(), k.str()) != known_.end();
      if (!known && (unknown == nullptr || k.source().begin.line < unknown->source().begin.line ||
                     (k.source().begin.line == unknown->source().begin.line &&
                      k.source().begin.column < unknown->source().begin.column))) {
        unknown = &k;
        unknown_node = &node;
      }
    }
    if (unknown != nullptr) {
      const bool is_table = unknown_node->is_table();
      record({unknown->source().begin.line, unknown->source().begin.column}, dotted(unknown->str()),
             is_table ? std::string() : formatTomlValue(*unknown_node),
             std::string(is_table ? "unknown table" : "unknown key") +
                 "; allowed here: " + knownList());
    }
  }
  for (const auto& [key, hint] : needed_) {
    if (present() && !has(key)) {
      require(key, hint);
    }
  }
  return status();
}

}  // namespace lenslet

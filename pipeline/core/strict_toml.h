#pragma once
// The one strict reader of TOML tables, shared by every file format: the unit
// configuration, camera files, scene files and the backends' settings tables
// (through hal::SettingsReader).
//
// A reader walks one table against a schema written as calls. Each call names
// a key, its type and its allowed values, and writes its output only when the
// key is present and valid: an absent key keeps the caller's default.
// finish() refuses every key that no call asked for. The first problem in the
// document wins; after it every call is a no-op, so readers need no error
// plumbing, and the error comes out of finish() (or error()).
//
// One wording, for every file and every problem:
//
//   <file>:<line>:<column>: <key>[ = <value>]: <problem>
//
// - <line>:<column> (both from 1) is where the value is, or the key for an
//   unknown key, or the table's header for a table-level problem or a missing
//   key; it is left out when the document gives no position.
// - <key> is the full dotted name; an element of an array is name[i], and
//   ARRAY INDICES COUNT FROM 1, like lines and columns: the first element of
//   background_rgb is background_rgb[1], the first [[presets.plane]] table
//   presets.plane[1].
// - <value> is the value as TOML writes it (5, 5.0, "five", [1, 2]); tables
//   have none.
// - <problem> is one of
//     out of range; allowed <lo> .. <hi>[ (<unit>)]
//     wrong type (<a float>); allowed <an integer in 1 .. 500 (lenses)>
//     not a choice; allowed "<a>", "<b>"
//     wrong length (<n> elements); allowed <an array of 3 numbers ...>
//     must not be empty
//     unknown key; allowed here: <keys asked for>
//     unknown table; allowed here: <keys asked for>
//     missing[ (<hint>)]
//   or the caller's own words for a check across keys (fail(), failTable()).
// e.g. "lenslet.toml:14:12: lens_array.pitch_mm = -5: out of range; allowed 0.1 .. 50 (mm)".
//
// Every error is ErrorKind::Configuration.
//
// Runs on: any one thread at a time (start-up, reload); not thread-safe.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "pipeline/core/result.h"

namespace lenslet {

template <typename E>
struct TomlChoice {
  std::string_view name;
  E value;
};

// Whether a string may be "".
enum class TomlEmpty { Allowed, Refused };

class TomlReader {
 public:
  // A reader over `table` (nullptr: a table the file leaves out; every get
  // keeps its default). `source` names the file in messages; `path` is the
  // table's dotted name ("" for a document's root, "camera.sim").
  TomlReader(const toml::table* table, std::string source, std::string path = {});

  bool present() const { return table_ != nullptr || array_ != nullptr; }
  // Whether the file gives the key (it is not read by this).
  bool has(std::string_view key) const;
  // The line of the key's value (0 when absent), to choose which of two
  // keys a cross-key failure points at.
  uint32_t lineOf(std::string_view key) const;
  // The type of the key's value; toml::node_type::none when absent.
  toml::node_type typeOf(std::string_view key) const;
  const std::string& source() const;
  const std::string& path() const { return path_; }
  std::string dotted(std::string_view key) const;

  // Numbers. Integral outputs take TOML integers only; floating outputs take
  // integers too (pitch_mm = 5 is as natural as 5.0) and must be finite (NaN
  // and infinity are out of every range); an infinite bound is no bound.
  // `unit` is shown after the range: "mm", "px; -1 = centred".
  template <typename T>
  requires(std::is_arithmetic_v<T> &&
           !std::is_same_v<T, bool>) bool get(std::string_view key, T& out,
                                              std::type_identity_t<T> lo,
                                              std::type_identity_t<T> hi,
                                              std::string_view unit = {}) {
    if constexpr (std::is_integral_v<T>) {
      const std::optional<int64_t> v =
          integer(key, static_cast<int64_t>(lo), static_cast<int64_t>(hi), unit);
      if (v) {
        out = static_cast<T>(*v);
      }
      return v.has_value();
    } else {
      const std::optional<double> v =
          number(key, static_cast<double>(lo), static_cast<double>(hi), unit);
      if (v) {
        out = static_cast<T>(*v);
      }
      return v.has_value();
    }
  }
  // A number above 0 (not 0 itself) and at most `hi`.
  bool getPositive(std::string_view key, double& out,
                   double hi = std::numeric_limits<double>::infinity(), std::string_view unit = {});
  bool get(std::string_view key, bool& out);
  bool get(std::string_view key, std::string& out, TomlEmpty empty = TomlEmpty::Allowed);

  // A string naming one of `choices`.
  template <typename E>
  bool choice(std::string_view key, std::initializer_list<TomlChoice<E>> choices, E& out) {
    std::vector<std::string_view> names;
    for (const TomlChoice<E>& c : choices) {
      names.push_back(c.name);
    }
    const std::optional<size_t> index = choose(key, names);
    if (index) {
      out = (choices.begin() + *index)->value;
    }
    return index.has_value();
  }
  bool choice(std::string_view key, std::initializer_list<std::string_view> choices,
              std::string& out);

  // An array of numbers of min_size .. max_size elements, each in lo .. hi.
  template <typename T>
  requires(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) bool get(
      std::string_view key, std::vector<T>& out, size_t min_size, size_t max_size,
      std::type_identity_t<T> lo, std::type_identity_t<T> hi, std::string_view unit = {}) {
    const std::optional<std::vector<double>> v =
        numbers(key, min_size, max_size, static_cast<double>(lo), static_cast<double>(hi), unit,
                std::is_integral_v<T>);
    if (v) {
      out.assign(v->begin(), v->end());
    }
    return v.has_value();
  }
  // An array of exactly N numbers, each in lo .. hi.
  template <typename T, size_t N>
  requires(std::is_arithmetic_v<T> &&
           !std::is_same_v<T, bool>) bool get(std::string_view key, std::array<T, N>& out,
                                              std::type_identity_t<T> lo,
                                              std::type_identity_t<T> hi,
                                              std::string_view unit = {}) {
    std::vector<T> v;
    if (!get(key, v, N, N, lo, hi, unit)) {
      return false;
    }
    std::copy(v.begin(), v.end(), out.begin());
    return true;
  }
  // An array of exactly N numbers, each above 0.
  template <size_t N>
  bool getPositive(std::string_view key, std::array<double, N>& out, std::string_view unit = {}) {
    const std::optional<std::vector<double>> v =
        numbers(key, N, N, 0.0, std::numeric_limits<double>::infinity(), unit, false, true);
    if (v) {
      std::copy(v->begin(), v->end(), out.begin());
    }
    return v.has_value();
  }
  bool get(std::string_view key, std::vector<std::string>& out);

  // A sub-table: a reader over nothing when absent (or after an error).
  TomlReader table(std::string_view key);
  // An array of tables ([[key]]), one reader an element, named key[1],
  // key[2], ...; empty when absent. Each reader must be finished.
  std::vector<TomlReader> tables(std::string_view key);

  // An array of min_size .. max_size values of any types, read as a table
  // whose keys are "1", "2", ... (named key[1], key[2], ...): for arrays of
  // values that are not all numbers or strings, such as colours. `allowed`
  // says what the array must be ("an array of 2 colours").
  TomlReader array(std::string_view key, size_t min_size, size_t max_size,
                   std::string_view allowed);

  // Fails with "<key>: missing[ (<hint>)]" at the table when it is absent.
  bool require(std::string_view key, std::string_view hint = {});
  // The table itself (nullptr when absent), for a reader elsewhere.
  const toml::table* tableNode() const { return table_; }
  // A reader of this document over `table`, a sub-table taken earlier with
  // table(key).tableNode(); named <path>.<key>.
  TomlReader child(const toml::table* table, std::string_view key) const;
  // The same, but reported by finish() after any unknown key, so that a
  // misspelt key reads as the typo it is rather than as the key it misses.
  // Returns whether the key is given.
  bool need(std::string_view key, std::string_view hint = {});
  // Marks a key as read without reading it (a table another reader reads).
  void skip(std::string_view key);
  // The keys the file gives, in file order.
  std::vector<std::string> keys() const;

  // A problem across keys, at a key this table gives (or at the table when
  // the file leaves the key out): "<key> = <value>: <problem>".
  void fail(std::string_view key, std::string_view problem);
  // "<key> = <value>: wrong type (<its type>); allowed <allowed>", for a key
  // whose value may have one of several types.
  void failType(std::string_view key, std::string_view allowed);
  // A problem with the table as a whole: "<path>: <problem>".
  void failTable(std::string_view problem);
  // A problem at the first of `dotted_keys` (full names, any table) that
  // some reader of this document has read; at no position if none was.
  void failAtFirstOf(std::initializer_list<std::string_view> dotted_keys, std::string_view problem);

  bool failed() const;
  // Refuses the first key (in file order) that no call asked for, then the
  // first key need() asked for that is absent; returns the document's first
  // error, if any.
  Status finish();
  // The document's first error, if any (without checking this table's keys).
  Status status() const;

 private:
  struct Position {
    uint32_t line = 0;
    uint32_t column = 0;
  };
  struct Read {
    Position position;
    std::string value;
  };
  struct State;

  TomlReader(const toml::table* table, std::shared_ptr<State> state, std::string path,
             Position position);

  const toml::node* lookup(std::string_view key) const;
  const toml::node* take(std::string_view key);
  std::optional<int64_t> integer(std::string_view key, int64_t lo, int64_t hi,
                                 std::string_view unit);
  std::optional<double> number(std::string_view key, double lo, double hi, std::string_view unit,
                               bool above_lo = false);
  std::optional<size_t> choose(std::string_view key, const std::vector<std::string_view>& names);
  std::optional<std::vector<double>> numbers(std::string_view key, size_t min_size, size_t max_size,
                                             double lo, double hi, std::string_view unit,
                                             bool integral, bool above_lo = false);
  void failNode(const toml::node& node, const std::string& dotted_key, std::string_view problem);
  void failType(const toml::node& node, const std::string& dotted_key, std::string_view allowed);
  void record(Position position, const std::string& dotted_key, const std::string& value,
              std::string_view problem);
  std::string knownList() const;

  const toml::table* table_;
  const toml::array* array_ = nullptr;  // set: a reader over an array (array())
  std::shared_ptr<State> state_;
  std::string path_;
  Position position_;
  std::vector<std::string> known_;                           // every key asked for, in order
  std::vector<std::pair<std::string, std::string>> needed_;  // need(): key, hint
};

// The pieces of the wording, for messages a reader's caller composes.
// Shortest text that reads back as the same double, fixed notation for
// everyday magnitudes ("0.0001", not "1e-04").
std::string formatTomlNumber(double v);
// "0.1 .. 50 (mm)"; no parentheses for an empty unit.
std::string formatTomlRange(double lo, double hi, std::string_view unit);
// The value as TOML writes it: 5, 5.0, "five", [1, 2], true.
std::string formatTomlValue(const toml::node& node);

}  // namespace lenslet

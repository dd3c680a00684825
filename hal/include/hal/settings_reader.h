#pragma once
// Strict reading of one backend's settings table: a thin adapter over the
// project's one strict TOML reader (pipeline/core/strict_toml.h), which gives
// the wording and index base of every message, e.g.
//   "config/sim.toml:14:7: camera.sim.fps = 500: out of range; allowed 1 .. 240".
// Each call names a key, its type and its allowed values, and writes the
// output only when the key is present and valid (absent keys keep their
// defaults). finish() refuses any key that no call consumed.
//
// Used by every backend's factory, so that all of them are equally strict.

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "pipeline/core/result.h"
#include "pipeline/core/strict_toml.h"

namespace lenslet::hal {

struct BackendContext;

// Runs on: the thread that creates the backend (start-up); not thread-safe.
class SettingsReader {
 public:
  // The context's table (nullptr: nothing to read, all defaults).
  explicit SettingsReader(const BackendContext& ctx);
  // `path` is the table's dotted name for messages ("camera.sim").
  SettingsReader(const toml::table* table, std::string source, std::string path);

  bool present() const { return reader_.present(); }
  bool has(std::string_view key) const { return reader_.has(key); }

  void integer(std::string_view key, int64_t lo, int64_t hi, int64_t& out) {
    reader_.get(key, out, lo, hi);
  }
  void integer(std::string_view key, int lo, int hi, int& out) { reader_.get(key, out, lo, hi); }
  // Accepts integers too.
  void number(std::string_view key, double lo, double hi, double& out) {
    reader_.get(key, out, lo, hi);
  }
  void boolean(std::string_view key, bool& out) { reader_.get(key, out); }
  void text(std::string_view key, std::string& out) { reader_.get(key, out); }
  void oneOf(std::string_view key, std::initializer_list<std::string_view> choices,
             std::string& out) {
    reader_.choice(key, choices, out);
  }
  void strings(std::string_view key, std::vector<std::string>& out) { reader_.get(key, out); }

  // An array of tables (e.g. faults = [{kind = "stall", at_ms = 10}, ...]):
  // calls `each` with a reader for every element, then finishes that reader.
  void tables(std::string_view key, const std::function<void(SettingsReader&)>& each);

  // A sub-table ([camera.sim.plane]): nullptr if absent (or not a table,
  // which is an error). Consumes the key; read it with child(table, key).
  const toml::table* table(std::string_view key) { return reader_.table(key).tableNode(); }
  SettingsReader child(const toml::table* table, std::string_view key) const {
    return SettingsReader(reader_.child(table, key));
  }

  // A problem with a key that was read (cross-key checks); at the key.
  void fail(std::string_view key, const std::string& message) { reader_.fail(key, message); }
  // A problem with the table as a whole.
  void failTable(const std::string& message) { reader_.failTable(message); }
  bool failed() const { return reader_.failed(); }

  // Refuses unconsumed keys; the first error, if any.
  Status finish() { return reader_.finish(); }

  const std::string& source() const { return reader_.source(); }
  const std::string& path() const { return reader_.path(); }
  std::string dotted(std::string_view key) const { return reader_.dotted(key); }

 private:
  explicit SettingsReader(TomlReader reader) : reader_(std::move(reader)) {}

  TomlReader reader_;
};

}  // namespace lenslet::hal

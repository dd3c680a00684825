#pragma once
// Strict reading of one backend's settings table. Each call names a key, its
// type and its allowed values, and writes the output only when the key is
// present and valid (absent keys keep their defaults). finish() refuses any
// key that no call consumed. The first problem wins and reads
//   <file>:<line>: <table>.<key>: <what is wrong>
// e.g. "config/sim.toml:14: camera.sim.fps: must be a number in 1 .. 240, not 500".
//
// Used by every backend's factory, so that all of them are equally strict.

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "pipeline/core/result.h"

namespace lenslet::hal {

struct BackendContext;

// Runs on: the thread that creates the backend (start-up); not thread-safe.
class SettingsReader {
 public:
  // The context's table (nullptr: nothing to read, all defaults).
  explicit SettingsReader(const BackendContext& ctx);
  // `path` is the table's dotted name for messages ("camera.sim").
  SettingsReader(const toml::table* table, std::string source, std::string path);

  bool present() const { return table_ != nullptr; }
  bool has(std::string_view key) const;

  void integer(std::string_view key, int64_t lo, int64_t hi, int64_t& out);
  void integer(std::string_view key, int lo, int hi, int& out);
  // Accepts integers too.
  void number(std::string_view key, double lo, double hi, double& out);
  void boolean(std::string_view key, bool& out);
  void text(std::string_view key, std::string& out);
  void oneOf(std::string_view key, std::initializer_list<std::string_view> choices,
             std::string& out);
  void strings(std::string_view key, std::vector<std::string>& out);

  // An array of tables (e.g. faults = [{kind = "stall", at_ms = 10}, ...]):
  // calls `each` with a reader for every element, then finishes that reader.
  void tables(std::string_view key, const std::function<void(SettingsReader&)>& each);

  // A sub-table ([camera.sim.plane]): nullptr if absent (or not a table,
  // which is an error). Consumes the key; read it with reader(table, key).
  const toml::table* table(std::string_view key);
  SettingsReader child(const toml::table* table, std::string_view key) const;

  // A problem with a key that was read (cross-key checks); at the key's line.
  void fail(std::string_view key, const std::string& message);
  // A problem with the table as a whole.
  void failTable(const std::string& message);
  bool failed() const { return state_->error.has_value(); }

  // Refuses unconsumed keys; the first error, if any.
  Status finish();

  const std::string& source() const { return state_->source; }
  const std::string& path() const { return path_; }
  std::string dotted(std::string_view key) const;

 private:
  struct State {
    std::string source;
    std::optional<Error> error;
  };
  SettingsReader(const toml::table* table, std::shared_ptr<State> state, std::string path,
                 uint32_t line);

  const toml::node* take(std::string_view key);
  void failAt(uint32_t line, const std::string& dotted_key, const std::string& message);
  uint32_t lineOf(std::string_view key) const;

  const toml::table* table_;
  std::shared_ptr<State> state_;
  std::string path_;
  uint32_t line_ = 0;
  std::set<std::string, std::less<>> consumed_;
};

}  // namespace lenslet::hal

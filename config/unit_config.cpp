#include "config/unit_config.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "pipeline/core/toml_names.h"

namespace lenslet {
namespace {

// A line number of 0 means "not in the file" (the key kept its default).
using Line = uint32_t;

// Shortest text that reads back as the same double; fixed notation for
// everyday magnitudes so that ranges read "0.0001 .. 100", not "1e-04 .. 100".
std::string formatNumber(double v) {
  std::array<char, 64> buf{};
  const double mag = std::fabs(v);
  const bool fixed = std::isfinite(v) && (mag == 0.0 || (mag >= 1e-6 && mag < 1e15));
  const auto res =
      fixed ? std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed)
            : std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

// For derived values, whose last digits are rounding noise.
std::string formatApprox(double v) {
  std::array<char, 64> buf{};
  const auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 6);
  return std::string(buf.data(), res.ptr);
}

std::string formatRange(double lo, double hi, std::string_view unit) {
  std::string s = formatNumber(lo) + " .. " + formatNumber(hi);
  if (!unit.empty()) {
    s += " (" + std::string(unit) + ")";
  }
  return s;
}

std::string typeName(const toml::node& node) {
  return std::string(tomlBareTypeName(node.type()));
}

// One parse: the source name, the first error (later reads become no-ops, so
// section readers need no error plumbing), and the line of every key read, so
// that checks spanning several tables can point at the keys involved.
class ConfigReader {
 public:
  explicit ConfigReader(std::string source) : source_(std::move(source)) {}

  bool failed() const { return error_.has_value(); }
  const Error& error() const { return *error_; }

  void fail(Line line, const std::string& message) {
    if (error_) {
      return;
    }
    std::string where = source_;
    if (line > 0) {
      where += ":" + std::to_string(line);
    }
    error_ = Error{where + ": " + message};
  }

  void noteLine(const std::string& dotted_key, Line line) { lines_[dotted_key] = line; }

  Line lineOf(std::string_view dotted_key) const {
    const auto it = lines_.find(dotted_key);
    return it == lines_.end() ? 0 : it->second;
  }

  // The first of `keys` that the file gives, so a cross-key error points at
  // the key the user most likely has to change.
  Line firstLineOf(std::initializer_list<std::string_view> keys) const {
    for (const std::string_view key : keys) {
      if (const Line line = lineOf(key); line > 0) {
        return line;
      }
    }
    return 0;
  }

 private:
  std::string source_;
  std::optional<Error> error_;
  std::map<std::string, Line, std::less<>> lines_;
};

template <typename E>
struct Choice {
  std::string_view name;
  E value;
};

// Reads one TOML table against a schema expressed as calls: each call names a
// key, its type and its allowed values, and writes the field only when the
// key is present and valid (absent keys keep their defaults). finish()
// refuses whatever the calls did not consume. A reader over no table (the
// file omits it) reads nothing.
class TableReader {
 public:
  TableReader(ConfigReader& config, const toml::table* table, std::string path, Line line)
      : config_(&config), table_(table), path_(std::move(path)), line_(line) {}

  bool present() const { return table_ != nullptr; }
  bool has(std::string_view key) const { return table_ && table_->contains(key); }
  Line line() const { return line_; }
  // Line of a key that has been read (0 if absent); keyLine() needs no read.
  Line lineOf(std::string_view key) const { return config_->lineOf(dotted(key)); }
  Line keyLine(std::string_view key) const {
    if (!table_) {
      return 0;
    }
    const auto it = table_->find(key);
    return it == table_->end() ? 0 : it->first.source().begin.line;
  }
  ConfigReader& config() const { return *config_; }

  std::string dotted(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }

  void fail(Line line, const std::string& message) const { config_->fail(line, message); }

  void integer(std::string_view key, int lo, int hi, std::string_view unit, int& out) {
    const toml::node* node = take(key);
    if (!node) {
      return;
    }
    const auto* v = node->as_integer();
    if (!v) {
      return failType(key, *node, "an integer, " + formatRange(lo, hi, unit));
    }
    const int64_t x = v->get();
    if (x < lo || x > hi) {
      return failRange(key, *node, std::to_string(x), formatRange(lo, hi, unit));
    }
    out = static_cast<int>(x);
  }

  // Accepts integers too: `pitch_mm = 5` is as natural as `pitch_mm = 5.0`.
  void number(std::string_view key, double lo, double hi, std::string_view unit, double& out) {
    const toml::node* node = take(key);
    if (!node) {
      return;
    }
    const std::optional<double> x = asNumber(*node);
    if (!x) {
      return failType(key, *node, "a number, " + formatRange(lo, hi, unit));
    }
    // Written so that NaN is out of range too.
    if (!(*x >= lo && *x <= hi)) {
      return failRange(key, *node, formatNumber(*x), formatRange(lo, hi, unit));
    }
    out = *x;
  }

  void text(std::string_view key, std::string& out) {
    const toml::node* node = take(key);
    if (!node) {
      return;
    }
    const auto* v = node->as_string();
    if (!v) {
      return failType(key, *node, "a non-empty string");
    }
    if (v->get().empty()) {
      return fail(node->source().begin.line, dotted(key) + " must not be empty");
    }
    out = v->get();
  }

  template <typename E>
  void choice(std::string_view key, std::initializer_list<Choice<E>> choices, E& out) {
    const toml::node* node = take(key);
    if (!node) {
      return;
    }
    std::string names;
    for (const Choice<E>& c : choices) {
      names += (names.empty() ? "\"" : ", \"") + std::string(c.name) + "\"";
    }
    const auto* v = node->as_string();
    if (!v) {
      return failType(key, *node, "a string, one of " + names);
    }
    for (const Choice<E>& c : choices) {
      if (v->get() == c.name) {
        out = c.value;
        return;
      }
    }
    fail(node->source().begin.line,
         dotted(key) + " = \"" + v->get() + "\" is not allowed; one of " + names);
  }

  // A fixed-length array of numbers, each in lo .. hi.
  template <size_t N>
  void numbers(std::string_view key, double lo, double hi, std::string_view unit,
               std::array<double, N>& out) {
    readArray<N>(key, "a number", "numbers", lo, hi, unit, out,
                 [](const toml::node& n) { return asNumber(n); });
  }

  // A fixed-length array of integers, each in lo .. hi.
  template <size_t N>
  void integers(std::string_view key, int lo, int hi, std::string_view unit,
                std::array<int, N>& out) {
    std::array<double, N> tmp{};
    const bool ok = readArray<N>(key, "an integer", "integers", lo, hi, unit, tmp,
                                 [](const toml::node& n) -> std::optional<double> {
                                   if (const auto* v = n.as_integer()) {
                                     return static_cast<double>(v->get());
                                   }
                                   return std::nullopt;
                                 });
    if (ok) {
      for (size_t i = 0; i < N; ++i) {
        out[i] = static_cast<int>(tmp[i]);
      }
    }
  }

  void boolean(std::string_view key, bool& out) {
    const toml::node* node = take(key);
    if (!node) {
      return;
    }
    const auto* v = node->as_boolean();
    if (!v) {
      return failType(key, *node, "true or false");
    }
    out = v->get();
  }

  // Consumes every sub-table not read so far and returns their names: the
  // backends' own tables ([camera.kinect2], ...), which their factories
  // read strictly once the backend is chosen.
  std::vector<std::string> otherTables() {
    std::vector<std::string> names;
    if (!table_ || config_->failed()) {
      return names;
    }
    for (const auto& [k, node] : *table_) {
      if (consumed_.count(k.str()) == 0 && node.is_table()) {
        names.push_back(std::string(k.str()));
        take(k.str());
      }
    }
    return names;
  }

  // A table of string values (button = action), in file order.
  std::vector<std::pair<std::string, std::pair<std::string, Line>>> stringTable(
      std::string_view key) {
    std::vector<std::pair<std::string, std::pair<std::string, Line>>> out;
    TableReader sub = table(key);
    if (!sub.table_ || config_->failed()) {
      return out;
    }
    for (const auto& [k, node] : *sub.table_) {
      sub.consumed_.emplace(k.str());
      const auto* v = node.as_string();
      if (!v) {
        sub.failType(k.str(), node, "a string");
        return {};
      }
      out.push_back({std::string(k.str()), {v->get(), k.source().begin.line}});
    }
    std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
      return a.second.second < b.second.second;
    });
    return out;
  }

  // A sub-table; a reader over nothing when absent or after a type error.
  TableReader table(std::string_view key) {
    const toml::node* node = take(key);
    if (!node) {
      return TableReader(*config_, nullptr, dotted(key), 0);
    }
    const toml::table* t = node->as_table();
    if (!t) {
      failType(key, *node, "a table");
    }
    return TableReader(*config_, t, dotted(key), node->source().begin.line);
  }

  // An array of tables ([[path.key]]). nullopt when absent or on error.
  std::optional<std::vector<TableReader>> tables(std::string_view key) {
    const toml::node* node = take(key);
    if (!node) {
      return std::nullopt;
    }
    const toml::array* a = node->as_array();
    if (!a || (!a->empty() && !a->is_array_of_tables())) {
      failType(key, *node, "an array of tables ([[" + dotted(key) + "]])");
      return std::nullopt;
    }
    std::vector<TableReader> readers;
    for (size_t i = 0; i < a->size(); ++i) {
      const toml::node& element = *a->get(i);
      const std::string path = dotted(key) + "[" + std::to_string(i + 1) + "]";
      readers.emplace_back(*config_, element.as_table(), path, element.source().begin.line);
    }
    return readers;
  }

  // Refuses the first key (in file order) that no call consumed.
  void finish() const {
    if (!table_ || config_->failed()) {
      return;
    }
    const toml::key* unknown = nullptr;
    const toml::node* unknown_node = nullptr;
    for (const auto& [k, node] : *table_) {
      if (consumed_.count(k.str()) == 0 &&
          (!unknown || k.source().begin.line < unknown->source().begin.line)) {
        unknown = &k;
        unknown_node = &node;
      }
    }
    if (unknown) {
      const char* what = unknown_node->is_table() ? "unknown table '" : "unknown key '";
      fail(unknown->source().begin.line, what + dotted(unknown->str()) + "'");
    }
  }

 private:
  static std::optional<double> asNumber(const toml::node& node) {
    if (const auto* f = node.as_floating_point()) {
      return f->get();
    }
    if (const auto* i = node.as_integer()) {
      return static_cast<double>(i->get());
    }
    return std::nullopt;
  }

  // Marks the key as known and returns its value, or nullptr when it is
  // absent or an error has already been recorded.
  const toml::node* take(std::string_view key) {
    consumed_.emplace(key);
    if (!table_ || config_->failed()) {
      return nullptr;
    }
    const auto it = table_->find(key);
    if (it == table_->end()) {
      return nullptr;
    }
    config_->noteLine(dotted(key), it->first.source().begin.line);
    return &it->second;
  }

  void failType(std::string_view key, const toml::node& node, const std::string& expected) const {
    fail(node.source().begin.line,
         dotted(key) + " must be " + expected + "; got " + typeName(node));
  }

  void failRange(std::string_view key, const toml::node& node, const std::string& value,
                 const std::string& range) const {
    fail(node.source().begin.line,
         dotted(key) + " = " + value + " is out of range; allowed " + range);
  }

  template <size_t N, typename Convert>
  bool readArray(std::string_view key, std::string_view one, std::string_view many, double lo,
                 double hi, std::string_view unit, std::array<double, N>& out, Convert convert) {
    const toml::node* node = take(key);
    if (!node) {
      return false;
    }
    const std::string range = formatRange(lo, hi, unit);
    const std::string expected =
        "an array of " + std::to_string(N) + " " + std::string(many) + ", each " + range;
    const toml::array* a = node->as_array();
    if (!a) {
      failType(key, *node, expected);
      return false;
    }
    if (a->size() != N) {
      fail(node->source().begin.line, dotted(key) + " must be " + expected + "; got " +
                                          std::to_string(a->size()) + " elements");
      return false;
    }
    std::array<double, N> tmp{};
    for (size_t i = 0; i < N; ++i) {
      const toml::node& element = *a->get(i);
      const std::string element_key = std::string(key) + "[" + std::to_string(i) + "]";
      const std::optional<double> x = convert(element);
      if (!x) {
        failType(element_key, element, std::string(one) + ", " + range);
        return false;
      }
      if (!(*x >= lo && *x <= hi)) {
        failRange(element_key, element, formatNumber(*x), range);
        return false;
      }
      tmp[i] = *x;
    }
    out = tmp;
    return true;
  }

  ConfigReader* config_;
  const toml::table* table_;
  std::string path_;
  Line line_;
  std::set<std::string, std::less<>> consumed_;
};

// ---- Sections. Each reads one top-level table into the config. ----

void readLensArray(TableReader& t, UnitConfig& c) {
  DisplaySpec& d = c.display;
  t.integer("count_x", 1, 500, "lenses", d.lenses_x);
  t.integer("count_y", 1, 500, "lenses", d.lenses_y);
  t.number("pitch_mm", 0.1, 50.0, "mm", d.lens_pitch_mm);
  t.number("focal_length_mm", 0.1, 1000.0, "mm", d.focal_length_mm);

  constexpr double kGapMin = 0.1;
  constexpr double kGapMax = 1000.0;
  if (t.has("central_depth_plane_mm") && t.has("gap_mm")) {
    t.fail(std::max(t.keyLine("gap_mm"), t.keyLine("central_depth_plane_mm")),
           "give at most one of " + t.dotted("central_depth_plane_mm") + " and " +
               t.dotted("gap_mm") + " (the gap follows from the central depth plane)");
    return;
  }
  t.number("gap_mm", kGapMin, kGapMax, "mm", d.gap_mm);

  // Inverts z = g f / (g - f) (real image, g > f) and z = -g f / (f - g)
  // (virtual image behind the array, g < f); both give g = z f / (z - f).
  std::optional<double> z;
  double z_value = 0.0;
  if (t.has("central_depth_plane_mm")) {
    t.number("central_depth_plane_mm", -20000.0, 20000.0, "mm", z_value);
    z = z_value;
  }
  if (!z || t.config().failed()) {
    return;
  }
  const double f = d.focal_length_mm;
  const std::string key = t.dotted("central_depth_plane_mm");
  const Line line = t.lineOf("central_depth_plane_mm");
  if (!(*z > f || *z < 0.0)) {
    t.fail(line, key + " = " + formatNumber(*z) + " gives no gap for " +
                     t.dotted("focal_length_mm") + " = " + formatNumber(f) + "; allowed > " +
                     formatNumber(f) + " (real image in front of the array) or < 0 (virtual " +
                     "image behind it)");
    return;
  }
  const double g = *z * f / (*z - f);
  if (!(g >= kGapMin && g <= kGapMax)) {
    t.fail(line, key + " = " + formatNumber(*z) + " gives a gap of " + formatApprox(g) +
                     " mm, outside the allowed " + formatRange(kGapMin, kGapMax, "mm") + " of " +
                     t.dotted("gap_mm"));
    return;
  }
  d.gap_mm = g;
}

void readPanel(TableReader& t, UnitConfig& c) {
  DisplaySpec& d = c.display;
  t.integer("width_px", 16, 16384, "px", d.panel_width_px);
  t.integer("height_px", 16, 16384, "px", d.panel_height_px);
  t.number("pixel_pitch_mm", 0.001, 5.0, "mm", d.panel_pixel_pitch_mm);
}

// After [panel]: the offsets' range is the panel size.
void readEia(TableReader& t, UnitConfig& c) {
  DisplaySpec& d = c.display;
  t.integer("pixels_per_lens", 0, 1000, "px; 0 = exact physical ratio", d.pixels_per_lens);
  t.integer("offset_x_px", -1, d.panel_width_px, "px; -1 = centred", d.eia_offset_x_px);
  t.integer("offset_y_px", -1, d.panel_height_px, "px; -1 = centred", d.eia_offset_y_px);
  std::array<int, 3> rgb{};
  std::transform(c.render.background_rgb.begin(), c.render.background_rgb.end(), rgb.begin(),
                 [](uint8_t v) { return int{v}; });
  t.integers<3>("background_rgb", 0, 255, "", rgb);
  std::transform(rgb.begin(), rgb.end(), c.render.background_rgb.begin(),
                 [](int v) { return static_cast<uint8_t>(v); });
}

void readMapping(TableReader& t, UnitConfig& c) {
  MappingSpec& m = c.mapping;
  t.choice<AnchorMode>("anchor", {{"auto", AnchorMode::Auto}, {"fixed", AnchorMode::Fixed}},
                       m.anchor);
  std::array<double, 3> anchor{m.fixed_anchor_mm.x, m.fixed_anchor_mm.y, m.fixed_anchor_mm.z};
  t.numbers<3>("anchor_mm", -20000.0, 20000.0, "mm", anchor);
  if (t.has("anchor_mm") && !t.config().failed() && !(anchor[2] > 0.0)) {
    t.fail(t.lineOf("anchor_mm"), t.dotted("anchor_mm") + "[2] = " + formatNumber(anchor[2]) +
                                      " is out of range; z must be > 0 (in front of the camera)");
    return;
  }
  m.fixed_anchor_mm = {anchor[0], anchor[1], anchor[2]};
  t.choice<ScaleMode>(
      "scale",
      {{"fill", ScaleMode::Fill}, {"paper", ScaleMode::Paper}, {"fixed", ScaleMode::Fixed}},
      m.scale);
  t.number("fill_fraction", 0.05, 1.0, "", m.fill_fraction);
  t.number("fixed_scale", 1e-4, 100.0, "display mm per camera mm", m.fixed_scale);
  t.number("depth_gain", 0.0, 100.0, "", m.depth_gain);
  t.number("max_depth_extent_mm", 0.1, 1000.0, "mm", m.max_depth_extent_mm);
  t.number("near_mm", 0.0, 20000.0, "mm", m.near_mm);
  t.number("far_mm", 0.0, 20000.0, "mm", m.far_mm);
  t.number("smoothing", 0.0, 0.999, "", m.smoothing);
  if (!t.config().failed() && !(m.near_mm < m.far_mm)) {
    const Line line = std::max(t.lineOf("near_mm"), t.lineOf("far_mm"));
    t.fail(line, t.dotted("near_mm") + " = " + formatNumber(m.near_mm) + " must be less than " +
                     t.dotted("far_mm") + " = " + formatNumber(m.far_mm));
  }
}

void readModel(TableReader& t, UnitConfig& c) {
  t.choice<ModelMethod>("method",
                        {{"polygon", ModelMethod::Polygon},
                         {"polygon-edge", ModelMethod::PolygonEdge},
                         {"points", ModelMethod::Points}},
                        c.method);
  t.number("edge_depth_ratio", 0.001, 1.0, "of the mean depth", c.mesh.edge_depth_ratio);
}

void readRender(TableReader& t, UnitConfig& c) {
  t.choice<Pickup>("pickup", {{"orthoscopic", Pickup::Orthoscopic}, {"direct", Pickup::Direct}},
                   c.render.pickup);
  t.integer("threads", 0, 256, "0 = one per online core", c.render.threads);
  t.choice<EmbreeIsa>("embree_isa",
                      {{"auto", EmbreeIsa::Auto},
                       {"sse4.2", EmbreeIsa::Sse42},
                       {"avx", EmbreeIsa::Avx},
                       {"avx2", EmbreeIsa::Avx2},
                       {"avx512", EmbreeIsa::Avx512}},
                      c.render.embree_isa);
  // A unit may be configured for kernels its CPU cannot run: refused here,
  // with what the CPU does offer, rather than ending in SIGILL at the first
  // frame.
  if (!t.config().failed() && !cpuOffersEmbreeIsa(c.render.embree_isa)) {
    std::string offered;
    for (EmbreeIsa isa : embreeIsasOfThisCpu()) {
      offered += (offered.empty() ? "\"" : ", \"") + std::string(embreeIsaName(isa)) + "\"";
    }
    t.fail(t.lineOf("embree_isa"), t.dotted("embree_isa") + " = \"" +
                                       std::string(embreeIsaName(c.render.embree_isa)) +
                                       "\" is not offered by this CPU; it offers \"auto\"" +
                                       (offered.empty() ? "" : ", " + offered));
  }
}

void readPresets(TableReader& t, UnitConfig& c) {
  if (auto planes = t.tables("plane")) {
    if (planes->empty()) {
      t.fail(t.lineOf("plane"), t.dotted("plane") + " must hold at least one plane");
      return;
    }
    std::vector<DepthPreset> presets;
    std::map<std::string, std::string> first_use;  // name -> dotted key of its first plane
    for (TableReader& p : *planes) {
      DepthPreset preset{"", 0.0};
      for (const char* key : {"name", "depth_mm"}) {
        if (!p.has(key)) {
          p.fail(p.line(), p.dotted(key) + " is missing; every plane needs a name and depth_mm");
          return;
        }
      }
      p.text("name", preset.name);
      p.number("depth_mm", -500.0, 500.0, "mm, non-zero", preset.depth_mm);
      p.finish();
      if (t.config().failed()) {
        return;
      }
      if (preset.depth_mm == 0.0) {
        p.fail(p.lineOf("depth_mm"),
               p.dotted("depth_mm") + " = 0 is out of range; allowed -500 .. 500 (mm, non-zero)");
        return;
      }
      const auto [it, inserted] = first_use.emplace(preset.name, p.dotted("name"));
      if (!inserted) {
        p.fail(p.lineOf("name"), p.dotted("name") + " = \"" + preset.name +
                                     "\" is already used by " + it->second +
                                     "; names must be unique");
        return;
      }
      presets.push_back(std::move(preset));
    }
    c.presets = std::move(presets);
    // A replaced list without `start` starts at its first plane, so that a
    // one-plane list needs no start key.
    if (!t.has("start")) {
      c.start_preset = 0;
    }
  }
  int start = c.start_preset + 1;  // the file is 1-based
  t.integer("start", 1, static_cast<int>(c.presets.size()),
            "index into " + t.dotted("plane") + ", 1-based", start);
  c.start_preset = start - 1;
}

void readBackendChoice(TableReader& t, BackendChoice& choice) {
  t.text("backend", choice.backend);
  choice.tables = t.otherTables();
}

void readCamera(TableReader& t, UnitConfig& c) {
  ServiceSpec& s = c.service;
  t.integer("retry_initial_ms", 10, 60000, "ms", s.camera_retry_initial_ms);
  t.integer("retry_max_ms", 10, 600000, "ms", s.camera_retry_max_ms);
  if (s.camera_retry_max_ms < s.camera_retry_initial_ms) {
    t.fail(t.lineOf("retry_max_ms"), t.dotted("retry_max_ms") + " must be at least " +
                                         t.dotted("retry_initial_ms") + " (" +
                                         std::to_string(s.camera_retry_initial_ms) + " ms)");
  }
  readBackendChoice(t, s.camera);
}

void readDisplay(TableReader& t, UnitConfig& c) {
  ServiceSpec& s = c.service;
  t.boolean("mirror", s.mirror);
  t.boolean("status_panel", s.status_panel);
  readBackendChoice(t, s.display);
}

void readButtons(TableReader& t, UnitConfig& c) {
  readBackendChoice(t, c.service.buttons);
}

// "preset N" (1-based), "next", "previous", "method", "freeze".
std::optional<UnitAction> parseAction(std::string_view text) {
  if (text == "next") {
    return UnitAction{UnitActionKind::NextPreset, 0};
  }
  if (text == "previous") {
    return UnitAction{UnitActionKind::PreviousPreset, 0};
  }
  if (text == "method") {
    return UnitAction{UnitActionKind::ToggleMethod, 0};
  }
  if (text == "freeze") {
    return UnitAction{UnitActionKind::Freeze, 0};
  }
  constexpr std::string_view kPreset = "preset ";
  if (text.substr(0, kPreset.size()) == kPreset) {
    const std::string_view digits = text.substr(kPreset.size());
    int n = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
    if (ec == std::errc() && end == digits.data() + digits.size() && n >= 1) {
      return UnitAction{UnitActionKind::SelectPreset, n - 1};
    }
  }
  return std::nullopt;
}

void readActionTable(TableReader& t, std::string_view key, const UnitConfig& c,
                     std::vector<ButtonBinding>& out) {
  if (!t.has(key)) {
    return;
  }
  out.clear();
  for (const auto& [button, value] : t.stringTable(key)) {
    const auto& [text, line] = value;
    const std::string where = t.dotted(key) + "." + button;
    const auto action = parseAction(text);
    if (!action) {
      t.fail(line, where + " = \"" + text +
                       "\" is not an action; one of \"preset N\" (N = 1 .. number of presets), "
                       "\"next\", \"previous\", \"method\", \"freeze\"");
      return;
    }
    if (action->kind == UnitActionKind::SelectPreset &&
        action->preset >= static_cast<int>(c.presets.size())) {
      t.fail(line, where + " = \"" + text + "\": there are only " +
                       std::to_string(c.presets.size()) + " presets");
      return;
    }
    out.push_back({button, *action});
  }
}

void readActions(TableReader& t, UnitConfig& c) {
  // The default bindings name presets 1 .. 3; a shorter preset list drops
  // the ones it lacks rather than refusing a file that never mentioned them.
  for (auto* list : {&c.service.on_press, &c.service.on_long_press}) {
    std::erase_if(*list, [&](const ButtonBinding& b) {
      return b.action.kind == UnitActionKind::SelectPreset &&
             b.action.preset >= static_cast<int>(c.presets.size());
    });
  }
  readActionTable(t, "press", c, c.service.on_press);
  readActionTable(t, "long_press", c, c.service.on_long_press);
}

void readService(TableReader& t, UnitConfig& c) {
  ServiceSpec& s = c.service;
  t.integer("watchdog_frame_age_ms", 100, 600000, "ms", s.watchdog_frame_age_ms);
  t.integer("status_interval_ms", 100, 60000, "ms", s.status_interval_ms);
}

struct Section {
  std::string_view name;
  void (*read)(TableReader&, UnitConfig&);
};

// Read in this order: a section may use values of those before it.
constexpr std::array kSections{
    Section{"lens_array", readLensArray},
    Section{"panel", readPanel},
    Section{"eia", readEia},
    Section{"mapping", readMapping},
    Section{"model", readModel},
    Section{"render", readRender},
    Section{"presets", readPresets},
    Section{"camera", readCamera},
    Section{"display", readDisplay},
    Section{"buttons", readButtons},
    Section{"actions", readActions},
    Section{"service", readService},
};

// Width in panel pixels of the EIA along one axis (optics.md, "Lens array
// and panel"). The epsilon keeps an exact ratio such as 5 / 0.1 from rounding
// up to one extra pixel.
int64_t eiaExtentPx(int lenses, double pitch_mm, double pixel_pitch_mm, int pixels_per_lens) {
  if (pixels_per_lens > 0) {
    return int64_t{lenses} * pixels_per_lens;
  }
  return static_cast<int64_t>(std::ceil(lenses * pitch_mm / pixel_pitch_mm - 1e-9));
}

void checkEiaFitsAxis(ConfigReader& r, const DisplaySpec& d, bool horizontal) {
  const int lenses = horizontal ? d.lenses_x : d.lenses_y;
  const int panel = horizontal ? d.panel_width_px : d.panel_height_px;
  const int offset = horizontal ? d.eia_offset_x_px : d.eia_offset_y_px;
  const std::string count_key = horizontal ? "lens_array.count_x" : "lens_array.count_y";
  const std::string panel_key = horizontal ? "panel.width_px" : "panel.height_px";
  const std::string offset_key = horizontal ? "eia.offset_x_px" : "eia.offset_y_px";

  const int64_t extent =
      eiaExtentPx(lenses, d.lens_pitch_mm, d.panel_pixel_pitch_mm, d.pixels_per_lens);
  const int64_t needed = extent + std::max(offset, 0);
  if (needed <= panel) {
    return;
  }
  std::string how = count_key + " " + std::to_string(lenses);
  if (d.pixels_per_lens > 0) {
    how += " x eia.pixels_per_lens " + std::to_string(d.pixels_per_lens);
  } else {
    how = "eia.pixels_per_lens 0, the exact ratio: ceil(" + how + " x lens_array.pitch_mm " +
          formatNumber(d.lens_pitch_mm) + " / panel.pixel_pitch_mm " +
          formatNumber(d.panel_pixel_pitch_mm) + ")";
  }
  std::string message = std::string("the EIA does not fit on the panel ") +
                        (horizontal ? "horizontally: " : "vertically: ");
  if (offset >= 0) {
    message += offset_key + " " + std::to_string(offset) + " + ";
  }
  message += "EIA " + std::string(horizontal ? "width " : "height ") + std::to_string(extent) +
             " px (" + how + ") > " + panel_key + " " + std::to_string(panel);
  const Line line = r.firstLineOf({offset_key, "eia.pixels_per_lens", count_key,
                                   "lens_array.pitch_mm", panel_key, "panel.pixel_pitch_mm"});
  r.fail(line, message);
}

Result<UnitConfig> readConfig(const toml::table& root, const std::string& source_name) {
  ConfigReader reader(source_name);
  UnitConfig config = defaultUnitConfig();
  TableReader top(reader, &root, "", 0);

  // Unknown tables first: a misspelt table name would otherwise surface as a
  // confusing error about its defaults.
  std::vector<TableReader> sections;
  sections.reserve(kSections.size());
  for (const Section& s : kSections) {
    sections.push_back(top.table(s.name));
  }
  top.finish();
  for (size_t i = 0; i < kSections.size() && !reader.failed(); ++i) {
    kSections[i].read(sections[i], config);
    sections[i].finish();
  }
  if (!reader.failed()) {
    checkEiaFitsAxis(reader, config.display, true);
    checkEiaFitsAxis(reader, config.display, false);
  }
  if (reader.failed()) {
    return reader.error();
  }
  config.document = std::make_shared<const toml::table>(root);
  config.source = source_name;
  return config;
}

}  // namespace

UnitConfig defaultUnitConfig() {
  return UnitConfig{};
}

Result<UnitConfig> parseUnitConfig(std::string_view toml_text, const std::string& source_name) {
  auto root = parseTomlDocument(toml_text, source_name);
  if (!root) {
    return root.error();
  }
  return readConfig(*root, source_name);
}

Result<UnitConfig> loadUnitConfig(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return Error{"cannot read configuration file '" + name +
                 "': " + (ec ? ec.message() : std::string("no such file"))};
  }
  if (std::filesystem::is_directory(path, ec)) {
    return Error{"cannot read configuration file '" + name + "': it is a directory"};
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Error{"cannot read configuration file '" + name + "': " + std::strerror(errno)};
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    return Error{"cannot read configuration file '" + name + "': read error"};
  }
  return parseUnitConfig(text.str(), name);
}

}  // namespace lenslet

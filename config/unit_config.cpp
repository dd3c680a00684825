#include "config/unit_config.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "pipeline/core/strict_toml.h"
#include "pipeline/core/text_file.h"
#include "pipeline/core/toml_names.h"

namespace lenslet {
namespace {

// For derived values, whose last digits are rounding noise.
std::string formatApprox(double v) {
  std::array<char, 64> buf{};
  const auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 6);
  return std::string(buf.data(), res.ptr);
}

// The sections' reader: the project's strict TOML reader
// (pipeline/core/strict_toml.h), which gives every message its wording.
using TableReader = TomlReader;

// ---- Sections. Each reads one top-level table into the config. ----

void readLensArray(TableReader& t, UnitConfig& c) {
  DisplaySpec& d = c.display;
  t.get("count_x", d.lenses_x, 1, 500, "lenses");
  t.get("count_y", d.lenses_y, 1, 500, "lenses");
  t.get("pitch_mm", d.lens_pitch_mm, 0.1, 50.0, "mm");
  t.get("focal_length_mm", d.focal_length_mm, 0.1, 1000.0, "mm");

  constexpr double kGapMin = 0.1;
  constexpr double kGapMax = 1000.0;
  if (t.has("central_depth_plane_mm") && t.has("gap_mm")) {
    t.fail(t.lineOf("gap_mm") >= t.lineOf("central_depth_plane_mm") ? "gap_mm"
                                                                    : "central_depth_plane_mm",
           "give at most one of " + t.dotted("central_depth_plane_mm") + " and " +
               t.dotted("gap_mm") + " (the gap follows from the central depth plane)");
    return;
  }
  t.get("gap_mm", d.gap_mm, kGapMin, kGapMax, "mm");

  // Inverts z = g f / (g - f) (real image, g > f) and z = -g f / (f - g)
  // (virtual image behind the array, g < f); both give g = z f / (z - f).
  std::optional<double> z;
  double z_value = 0.0;
  if (t.has("central_depth_plane_mm")) {
    t.get("central_depth_plane_mm", z_value, -20000.0, 20000.0, "mm");
    z = z_value;
  }
  if (!z || t.failed()) {
    return;
  }
  const double f = d.focal_length_mm;
  if (!(*z > f || *z < 0.0)) {
    t.fail("central_depth_plane_mm",
           "gives no gap for " + t.dotted("focal_length_mm") + " = " + formatTomlNumber(f) +
               "; allowed > " + formatTomlNumber(f) +
               " (real image in front of the array) or < 0 (virtual image behind it)");
    return;
  }
  const double g = *z * f / (*z - f);
  if (!(g >= kGapMin && g <= kGapMax)) {
    t.fail("central_depth_plane_mm",
           "gives a gap of " + formatApprox(g) + " mm, outside the allowed " +
               formatTomlRange(kGapMin, kGapMax, "mm") + " of " + t.dotted("gap_mm"));
    return;
  }
  d.gap_mm = g;
}

void readPanel(TableReader& t, UnitConfig& c) {
  DisplaySpec& d = c.display;
  t.get("width_px", d.panel_width_px, 16, 16384, "px");
  t.get("height_px", d.panel_height_px, 16, 16384, "px");
  t.get("pixel_pitch_mm", d.panel_pixel_pitch_mm, 0.001, 5.0, "mm");
}

// After [panel]: the offsets' range is the panel size.
void readEia(TableReader& t, UnitConfig& c) {
  DisplaySpec& d = c.display;
  t.get("pixels_per_lens", d.pixels_per_lens, 0, 1000, "px; 0 = exact physical ratio");
  t.get("offset_x_px", d.eia_offset_x_px, -1, d.panel_width_px, "px; -1 = centred");
  t.get("offset_y_px", d.eia_offset_y_px, -1, d.panel_height_px, "px; -1 = centred");
  std::array<int, 3> rgb{};
  std::transform(c.render.background_rgb.begin(), c.render.background_rgb.end(), rgb.begin(),
                 [](uint8_t v) { return int{v}; });
  t.get("background_rgb", rgb, 0, 255);
  std::transform(rgb.begin(), rgb.end(), c.render.background_rgb.begin(),
                 [](int v) { return static_cast<uint8_t>(v); });
}

void readMapping(TableReader& t, UnitConfig& c) {
  MappingSpec& m = c.mapping;
  t.choice<AnchorMode>("anchor", {{"auto", AnchorMode::Auto}, {"fixed", AnchorMode::Fixed}},
                       m.anchor);
  std::array<double, 3> anchor{m.fixed_anchor_mm.x, m.fixed_anchor_mm.y, m.fixed_anchor_mm.z};
  t.get("anchor_mm", anchor, -20000.0, 20000.0, "mm");
  if (t.has("anchor_mm") && !t.failed() && !(anchor[2] > 0.0)) {
    t.fail("anchor_mm",
           "z (the 3rd element) is out of range; allowed > 0 (in front of the camera)");
    return;
  }
  m.fixed_anchor_mm = {anchor[0], anchor[1], anchor[2]};
  t.choice<ScaleMode>(
      "scale",
      {{"fill", ScaleMode::Fill}, {"paper", ScaleMode::Paper}, {"fixed", ScaleMode::Fixed}},
      m.scale);
  t.get("fill_fraction", m.fill_fraction, 0.05, 1.0, "");
  t.get("frame_height_mm", m.frame_height_mm, 0.0, 20000.0, "mm; 0 = the whole subject");
  t.get("fixed_scale", m.fixed_scale, 1e-4, 100.0, "display mm per camera mm");
  t.get("depth_gain", m.depth_gain, 0.0, 100.0, "");
  t.get("max_depth_extent_mm", m.max_depth_extent_mm, 0.1, 1000.0, "mm");
  t.get("near_mm", m.near_mm, 0.0, 20000.0, "mm");
  t.get("far_mm", m.far_mm, 0.0, 20000.0, "mm");
  t.get("smoothing", m.smoothing, 0.0, 0.999, "");
  if (!t.failed() && !(m.near_mm < m.far_mm)) {
    // At the later of the two, the one most likely changed last.
    if (t.lineOf("near_mm") > t.lineOf("far_mm")) {
      t.fail("near_mm",
             "must be less than " + t.dotted("far_mm") + " = " + formatTomlNumber(m.far_mm));
    } else {
      t.fail("far_mm",
             "must be more than " + t.dotted("near_mm") + " = " + formatTomlNumber(m.near_mm));
    }
  }
}

void readModel(TableReader& t, UnitConfig& c) {
  t.choice<ModelMethod>("method",
                        {{"polygon", ModelMethod::Polygon},
                         {"polygon-edge", ModelMethod::PolygonEdge},
                         {"polygon-outline", ModelMethod::PolygonOutline},
                         {"points", ModelMethod::Points}},
                        c.method);
  t.get("edge_depth_ratio", c.mesh.edge_depth_ratio, 0.001, 1.0, "of the mean depth");
  t.get("max_incidence_deg", c.mesh.max_incidence_deg, 1.0, 89.0, "degrees");
  t.get("noise_sigmas", c.mesh.noise_sigmas, 0.0, 20.0, "noise sigmas");
}

void readDepthFilter(TableReader& t, UnitConfig& c) {
  TemporalFilterSpec& f = c.depth_filter;
  t.get("enabled", f.enabled);
  t.get("alpha", f.alpha, 0.01, 1.0, "1 = no filtering");
  t.get("gate_sigmas", f.gate_sigmas, 0.5, 20.0, "noise sigmas");
  t.get("noise_scale", f.noise_scale, 0.1, 20.0, "of the Kinect v2 model");
  t.get("neighbour_slope", f.neighbour_slope, 0.0, 0.2, "of the depth");
  t.get("min_depth_support", f.min_depth_support, 0, 8, "neighbours");
  t.get("min_hole_support", f.min_hole_support, 0, 8, "neighbours");
}

void readRender(TableReader& t, UnitConfig& c) {
  t.choice<Pickup>("pickup", {{"orthoscopic", Pickup::Orthoscopic}, {"direct", Pickup::Direct}},
                   c.render.pickup);
  t.get("threads", c.render.threads, 0, 256, "0 = one per online core");
  t.choice<EmbreeIsa>("embree_isa",
                      {{"auto", EmbreeIsa::Auto},
                       {"sse4.2", EmbreeIsa::Sse42},
                       {"avx", EmbreeIsa::Avx},
                       {"avx2", EmbreeIsa::Avx2},
                       {"avx512", EmbreeIsa::Avx512}},
                      c.render.embree_isa);
  t.choice<Tracer>("tracer", {{"heightfield", Tracer::HeightField}, {"embree", Tracer::Embree}},
                   c.render.tracer);
  // A unit may be configured for kernels its CPU cannot run: refused here,
  // with what the CPU does offer, rather than ending in SIGILL at the first
  // frame.
  if (!t.failed() && !cpuOffersEmbreeIsa(c.render.embree_isa)) {
    std::string offered;
    for (EmbreeIsa isa : embreeIsasOfThisCpu()) {
      offered += (offered.empty() ? "\"" : ", \"") + std::string(embreeIsaName(isa)) + "\"";
    }
    t.fail("embree_isa", "is not offered by this CPU; it offers \"auto\"" +
                             (offered.empty() ? "" : ", " + offered));
  }
}

void readPresets(TableReader& t, UnitConfig& c) {
  if (t.has("plane")) {
    std::vector<TableReader> planes = t.tables("plane");
    if (planes.empty() && !t.failed()) {
      t.fail("plane", "must hold at least one plane");
    }
    if (t.failed()) {
      return;
    }
    std::vector<DepthPreset> presets;
    std::map<std::string, std::string> first_use;  // name -> dotted key of its first plane
    for (TableReader& p : planes) {
      DepthPreset preset{"", 0.0};
      for (const char* key : {"name", "depth_mm"}) {
        if (!p.require(key, "every plane needs a name and depth_mm")) {
          return;
        }
      }
      p.get("name", preset.name, TomlEmpty::Refused);
      p.get("depth_mm", preset.depth_mm, -500.0, 500.0, "mm, non-zero");
      [[maybe_unused]] const Status finished = p.finish();
      if (t.failed()) {
        return;
      }
      if (preset.depth_mm == 0.0) {
        p.fail("depth_mm", "out of range; allowed -500 .. 500 (mm, non-zero)");
        return;
      }
      const auto [it, inserted] = first_use.emplace(preset.name, p.dotted("name"));
      if (!inserted) {
        p.fail("name", "is already used by " + it->second + "; names must be unique");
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
  t.get("start", start, 1, static_cast<int>(c.presets.size()),
        "index into " + t.dotted("plane") + ", 1-based");
  c.start_preset = start - 1;
}

void readBackendChoice(TableReader& t, BackendChoice& choice) {
  t.get("backend", choice.backend, TomlEmpty::Refused);
  // The backends' own tables ([camera.kinect2], ...), which their factories
  // read strictly once the backend is chosen.
  choice.tables.clear();
  for (const std::string& key : t.keys()) {
    if (key != "backend" && t.typeOf(key) == toml::node_type::table) {
      t.skip(key);
      choice.tables.push_back(key);
    }
  }
  std::sort(choice.tables.begin(), choice.tables.end());  // by name, as always
}

void readCamera(TableReader& t, UnitConfig& c) {
  ServiceSpec& s = c.service;
  t.get("retry_initial_ms", s.camera_retry_initial_ms, 10, 60000, "ms");
  t.get("retry_max_ms", s.camera_retry_max_ms, 10, 600000, "ms");
  if (s.camera_retry_max_ms < s.camera_retry_initial_ms) {
    t.fail("retry_max_ms", "must be at least " + t.dotted("retry_initial_ms") + " (" +
                               std::to_string(s.camera_retry_initial_ms) + " ms)");
  }
  readBackendChoice(t, s.camera);
}

void readDisplay(TableReader& t, UnitConfig& c) {
  ServiceSpec& s = c.service;
  t.get("mirror", s.mirror);
  t.get("status_panel", s.status_panel);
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
  TableReader table = t.table(key);
  if (!table.present()) {
    return;
  }
  out.clear();
  for (const std::string& button : table.keys()) {  // in file order
    std::string text;
    if (!table.get(button, text)) {
      return;
    }
    const auto action = parseAction(text);
    if (!action) {
      table.fail(button,
                 "is not an action; allowed \"preset N\" (N = 1 .. number of presets), "
                 "\"next\", \"previous\", \"method\", \"freeze\"");
      return;
    }
    if (action->kind == UnitActionKind::SelectPreset &&
        action->preset >= static_cast<int>(c.presets.size())) {
      table.fail(button, "names a preset, but there are only " + std::to_string(c.presets.size()) +
                             " presets");
      return;
    }
    out.push_back({button, *action});
  }
  [[maybe_unused]] const Status status = table.finish();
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
  t.get("watchdog_frame_age_ms", s.watchdog_frame_age_ms, 100, 600000, "ms");
  t.get("status_interval_ms", s.status_interval_ms, 100, 60000, "ms");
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
    Section{"depth_filter", readDepthFilter},
    Section{"render", readRender},
    Section{"presets", readPresets},
    Section{"camera", readCamera},
    Section{"display", readDisplay},
    Section{"buttons", readButtons},
    Section{"actions", readActions},
    Section{"service", readService},
};

// Width in panel pixels of the EIA along one axis (docs/spec/optics.md
// §2). The epsilon keeps an exact ratio such as 5 / 0.1 from rounding
// up to one extra pixel.
int64_t eiaExtentPx(int lenses, double pitch_mm, double pixel_pitch_mm, int pixels_per_lens) {
  if (pixels_per_lens > 0) {
    return int64_t{lenses} * pixels_per_lens;
  }
  return static_cast<int64_t>(std::ceil(lenses * pitch_mm / pixel_pitch_mm - 1e-9));
}

void checkEiaFitsAxis(TableReader& root, const DisplaySpec& d, bool horizontal) {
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
          formatTomlNumber(d.lens_pitch_mm) + " / panel.pixel_pitch_mm " +
          formatTomlNumber(d.panel_pixel_pitch_mm) + ")";
  }
  std::string message = std::string("the EIA does not fit on the panel ") +
                        (horizontal ? "horizontally: " : "vertically: ");
  if (offset >= 0) {
    message += offset_key + " " + std::to_string(offset) + " + ";
  }
  message += "EIA " + std::string(horizontal ? "width " : "height ") + std::to_string(extent) +
             " px (" + how + ") > " + panel_key + " " + std::to_string(panel);
  // At the first key the file gives, the one the user most likely has to change.
  root.failAtFirstOf({offset_key, "eia.pixels_per_lens", count_key, "lens_array.pitch_mm",
                      panel_key, "panel.pixel_pitch_mm"},
                     message);
}

Result<UnitConfig> readConfig(const toml::table& root, const std::string& source_name) {
  UnitConfig config = defaultUnitConfig();
  TableReader top(&root, source_name);

  // Unknown tables first: a misspelt table name would otherwise surface as a
  // confusing error about its defaults.
  std::vector<TableReader> sections;
  sections.reserve(kSections.size());
  for (const Section& s : kSections) {
    sections.push_back(top.table(s.name));
  }
  [[maybe_unused]] Status status = top.finish();
  for (size_t i = 0; i < kSections.size() && !top.failed(); ++i) {
    kSections[i].read(sections[i], config);
    status = sections[i].finish();
  }
  if (!top.failed()) {
    checkEiaFitsAxis(top, config.display, true);
    checkEiaFitsAxis(top, config.display, false);
  }
  if (Status s = top.status(); !s) {
    return s.error();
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
  Result<std::string> text = readTextFile(path, "configuration file");
  if (!text) {
    return text.error();
  }
  return parseUnitConfig(*text, path.string());
}

}  // namespace lenslet

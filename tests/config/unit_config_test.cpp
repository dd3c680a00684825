#include "config/unit_config.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

namespace lenslet {
namespace {

const std::filesystem::path kShippedConfig =
    std::filesystem::path(LENSLET_SOURCE_DIR) / "config" / "lenslet.toml";

Result<UnitConfig> parse(std::string_view text) {
  return parseUnitConfig(text, "test.toml");
}

// Every substring must appear in the error message.
void expectError(std::string_view text, std::initializer_list<std::string_view> parts) {
  const Result<UnitConfig> r = parse(text);
  ASSERT_FALSE(r.ok()) << "accepted:\n" << text;
  for (const std::string_view part : parts) {
    EXPECT_NE(r.error().message.find(part), std::string::npos)
        << "'" << part << "' not in: " << r.error().message;
  }
}

void expectSameConfig(const UnitConfig& a, const UnitConfig& b) {
  EXPECT_EQ(a.display.lenses_x, b.display.lenses_x);
  EXPECT_EQ(a.display.lenses_y, b.display.lenses_y);
  EXPECT_EQ(a.display.lens_pitch_mm, b.display.lens_pitch_mm);
  EXPECT_EQ(a.display.focal_length_mm, b.display.focal_length_mm);
  EXPECT_EQ(a.display.gap_mm, b.display.gap_mm);
  EXPECT_EQ(a.display.panel_width_px, b.display.panel_width_px);
  EXPECT_EQ(a.display.panel_height_px, b.display.panel_height_px);
  EXPECT_EQ(a.display.panel_pixel_pitch_mm, b.display.panel_pixel_pitch_mm);
  EXPECT_EQ(a.display.pixels_per_lens, b.display.pixels_per_lens);
  EXPECT_EQ(a.display.eia_offset_x_px, b.display.eia_offset_x_px);
  EXPECT_EQ(a.display.eia_offset_y_px, b.display.eia_offset_y_px);

  EXPECT_EQ(a.mapping.anchor, b.mapping.anchor);
  EXPECT_EQ(a.mapping.fixed_anchor_mm, b.mapping.fixed_anchor_mm);
  EXPECT_EQ(a.mapping.scale, b.mapping.scale);
  EXPECT_EQ(a.mapping.fill_fraction, b.mapping.fill_fraction);
  EXPECT_EQ(a.mapping.fixed_scale, b.mapping.fixed_scale);
  EXPECT_EQ(a.mapping.depth_gain, b.mapping.depth_gain);
  EXPECT_EQ(a.mapping.max_depth_extent_mm, b.mapping.max_depth_extent_mm);
  EXPECT_EQ(a.mapping.near_mm, b.mapping.near_mm);
  EXPECT_EQ(a.mapping.far_mm, b.mapping.far_mm);
  EXPECT_EQ(a.mapping.smoothing, b.mapping.smoothing);

  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.mesh.edge_depth_ratio, b.mesh.edge_depth_ratio);
  EXPECT_EQ(a.mesh.max_incidence_deg, b.mesh.max_incidence_deg);
  EXPECT_EQ(a.mesh.noise_sigmas, b.mesh.noise_sigmas);
  EXPECT_EQ(a.render.pickup, b.render.pickup);
  EXPECT_EQ(a.render.background_rgb, b.render.background_rgb);
  EXPECT_EQ(a.render.threads, b.render.threads);
  EXPECT_EQ(a.render.tracer, b.render.tracer);

  ASSERT_EQ(a.presets.size(), b.presets.size());
  for (size_t i = 0; i < a.presets.size(); ++i) {
    EXPECT_EQ(a.presets[i].name, b.presets[i].name) << "preset " << i;
    EXPECT_EQ(a.presets[i].depth_mm, b.presets[i].depth_mm) << "preset " << i;
  }
  EXPECT_EQ(a.start_preset, b.start_preset);

  const ServiceSpec& sa = a.service;
  const ServiceSpec& sb = b.service;
  EXPECT_EQ(sa.camera.backend, sb.camera.backend);
  EXPECT_EQ(sa.display.backend, sb.display.backend);
  EXPECT_EQ(sa.buttons.backend, sb.buttons.backend);
  EXPECT_EQ(sa.camera_retry_initial_ms, sb.camera_retry_initial_ms);
  EXPECT_EQ(sa.camera_retry_max_ms, sb.camera_retry_max_ms);
  EXPECT_EQ(sa.mirror, sb.mirror);
  EXPECT_EQ(sa.status_panel, sb.status_panel);
  EXPECT_EQ(sa.watchdog_frame_age_ms, sb.watchdog_frame_age_ms);
  EXPECT_EQ(sa.status_interval_ms, sb.status_interval_ms);
  // One binding per button; their order carries no meaning.
  const auto byButton = [](std::vector<ButtonBinding> list) {
    std::sort(list.begin(), list.end(),
              [](const ButtonBinding& x, const ButtonBinding& y) { return x.button < y.button; });
    return list;
  };
  for (const auto& [pa, pb] :
       {std::pair{&sa.on_press, &sb.on_press}, std::pair{&sa.on_long_press, &sb.on_long_press}}) {
    const auto la = byButton(*pa);
    const auto lb = byButton(*pb);
    ASSERT_EQ(la.size(), lb.size());
    for (size_t i = 0; i < la.size(); ++i) {
      EXPECT_EQ(la[i].button, lb[i].button);
      EXPECT_EQ(la[i].action.kind, lb[i].action.kind);
      EXPECT_EQ(la[i].action.preset, lb[i].action.preset);
    }
  }
}

TEST(UnitConfig, DefaultsAreThePapersSetup) {
  const UnitConfig c = defaultUnitConfig();
  EXPECT_EQ(c.display.lenses_x, 30);
  EXPECT_EQ(c.display.lens_pitch_mm, 5.0);
  EXPECT_EQ(c.display.pixels_per_lens, 28);
  EXPECT_NEAR(c.display.gap_mm, 13.0303, 1e-4);
  ASSERT_EQ(c.presets.size(), 3u);
  EXPECT_EQ(c.presets[1].depth_mm, 43.0);
  EXPECT_EQ(c.start_preset, 1);
}

TEST(UnitConfig, ShippedFileEqualsDefaults) {
  const Result<UnitConfig> r = loadUnitConfig(kShippedConfig);
  ASSERT_TRUE(r.ok()) << r.error().message;
  expectSameConfig(*r, defaultUnitConfig());
}

TEST(UnitConfig, EmptyFileGivesDefaults) {
  const Result<UnitConfig> r = parse("");
  ASSERT_TRUE(r.ok()) << r.error().message;
  expectSameConfig(*r, defaultUnitConfig());
}

TEST(UnitConfig, EveryKeyNonDefaultIsReadBack) {
  const Result<UnitConfig> r = parse(R"(
[lens_array]
count_x = 20
count_y = 10
pitch_mm = 4          # an integer where a float is expected
focal_length_mm = 8.0
gap_mm = 9.5

[panel]
width_px = 1920
height_px = 1080
pixel_pitch_mm = 0.25

[eia]
pixels_per_lens = 0
offset_x_px = 100
offset_y_px = 50
background_rgb = [10, 20, 30]

[mapping]
anchor = "fixed"
anchor_mm = [-10, 20.5, 1500]
scale = "paper"
fill_fraction = 0.5
fixed_scale = 0.25
depth_gain = 2.5
max_depth_extent_mm = 30
near_mm = 800
far_mm = 3000
smoothing = 0.9

[model]
method = "polygon-edge"
edge_depth_ratio = 0.05

[render]
pickup = "direct"
threads = 4
tracer = "embree"

[presets]
start = 3

[[presets.plane]]
name = "a"
depth_mm = -20

[[presets.plane]]
name = "b"
depth_mm = 25.5

[[presets.plane]]
name = "c"
depth_mm = 60

[[presets.plane]]
name = "d"
depth_mm = 70
)");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const UnitConfig& c = *r;
  EXPECT_EQ(c.display.lenses_x, 20);
  EXPECT_EQ(c.display.lenses_y, 10);
  EXPECT_EQ(c.display.lens_pitch_mm, 4.0);
  EXPECT_EQ(c.display.focal_length_mm, 8.0);
  EXPECT_EQ(c.display.gap_mm, 9.5);
  EXPECT_EQ(c.display.panel_width_px, 1920);
  EXPECT_EQ(c.display.panel_height_px, 1080);
  EXPECT_EQ(c.display.panel_pixel_pitch_mm, 0.25);
  EXPECT_EQ(c.display.pixels_per_lens, 0);
  EXPECT_EQ(c.display.eia_offset_x_px, 100);
  EXPECT_EQ(c.display.eia_offset_y_px, 50);
  EXPECT_EQ(c.render.background_rgb, (std::array<uint8_t, 3>{10, 20, 30}));
  EXPECT_EQ(c.mapping.anchor, AnchorMode::Fixed);
  EXPECT_EQ(c.mapping.fixed_anchor_mm, (Vec3{-10, 20.5, 1500}));
  EXPECT_EQ(c.mapping.scale, ScaleMode::Paper);
  EXPECT_EQ(c.mapping.fill_fraction, 0.5);
  EXPECT_EQ(c.mapping.fixed_scale, 0.25);
  EXPECT_EQ(c.mapping.depth_gain, 2.5);
  EXPECT_EQ(c.mapping.max_depth_extent_mm, 30.0);
  EXPECT_EQ(c.mapping.near_mm, 800.0);
  EXPECT_EQ(c.mapping.far_mm, 3000.0);
  EXPECT_EQ(c.mapping.smoothing, 0.9);
  EXPECT_EQ(c.method, ModelMethod::PolygonEdge);
  EXPECT_EQ(c.mesh.edge_depth_ratio, 0.05);
  EXPECT_EQ(c.render.pickup, Pickup::Direct);
  EXPECT_EQ(c.render.threads, 4);
  EXPECT_EQ(c.render.tracer, Tracer::Embree);
  ASSERT_EQ(c.presets.size(), 4u);
  EXPECT_EQ(c.presets[0].name, "a");
  EXPECT_EQ(c.presets[0].depth_mm, -20.0);
  EXPECT_EQ(c.presets[1].name, "b");
  EXPECT_EQ(c.presets[1].depth_mm, 25.5);
  EXPECT_EQ(c.presets[3].name, "d");
  EXPECT_EQ(c.presets[3].depth_mm, 70.0);
  EXPECT_EQ(c.start_preset, 2);  // start = 3, 1-based
}

TEST(UnitConfig, OtherChoicesAreRead) {
  const Result<UnitConfig> r = parse(R"(
[mapping]
scale = "fixed"
[model]
method = "points"
)");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->mapping.scale, ScaleMode::Fixed);
  EXPECT_EQ(r->method, ModelMethod::Points);
}

TEST(UnitConfig, GapFromCentralDepthPlane) {
  // Real image: z = 43, f = 10 -> g = z f / (z - f) = 430 / 33 = 13.0303 mm.
  Result<UnitConfig> r = parse("[lens_array]\nfocal_length_mm = 10\ncentral_depth_plane_mm = 43\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->display.gap_mm, 13.0303, 1e-4);
  EXPECT_DOUBLE_EQ(r->display.gap_mm, 430.0 / 33.0);

  // Virtual image behind the array: z = -20, f = 10 -> g = -z f / (f - z) = 200 / 30 = 6.6667 mm;
  // check: -g f / (f - g) = -(20/3 * 10) / (10/3) = -20.
  r = parse("[lens_array]\nfocal_length_mm = 10\ncentral_depth_plane_mm = -20\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->display.gap_mm, 6.66667, 1e-5);

  // The focal length is read before the plane whatever the order in the file.
  r = parse("[lens_array]\ncentral_depth_plane_mm = 30\nfocal_length_mm = 20\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_DOUBLE_EQ(r->display.gap_mm, 60.0);  // 30 * 20 / 10
}

TEST(UnitConfig, CentralDepthPlaneWithoutRealGapIsRefused) {
  // 0 < z <= f has no gap.
  expectError("[lens_array]\nfocal_length_mm = 10\ncentral_depth_plane_mm = 8\n",
              {"test.toml:3:", "lens_array.central_depth_plane_mm", "> 10", "< 0"});
  // z just above f needs a gap beyond 1000 mm.
  expectError("[lens_array]\ncentral_depth_plane_mm = 10.05\n",
              {"test.toml:2:", "lens_array.central_depth_plane_mm", "0.1 .. 1000"});
}

TEST(UnitConfig, BothGapAndCentralDepthPlaneAreRefused) {
  expectError(R"([lens_array]
count_x = 30
central_depth_plane_mm = 43
gap_mm = 13
)",
              {"test.toml:4:", "lens_array.central_depth_plane_mm", "lens_array.gap_mm"});
}

TEST(UnitConfig, EmbreeIsaIsReadAndOneTheCpuLacksIsRefused) {
  for (EmbreeIsa isa : embreeIsasOfThisCpu()) {
    const Result<UnitConfig> r =
        parse("[render]\nembree_isa = \"" + std::string(embreeIsaName(isa)) + "\"\n");
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->render.embree_isa, isa);
  }
  expectError("[render]\nembree_isa = \"avx3\"\n",
              {"test.toml:2:", "render.embree_isa", "avx3", "avx512"});
  const std::vector<EmbreeIsa> offered = embreeIsasOfThisCpu();
  for (EmbreeIsa isa : {EmbreeIsa::Avx512, EmbreeIsa::Avx2, EmbreeIsa::Avx, EmbreeIsa::Sse42}) {
    if (std::find(offered.begin(), offered.end(), isa) == offered.end()) {
      const Result<UnitConfig> r =
          parse("[render]\nembree_isa = \"" + std::string(embreeIsaName(isa)) + "\"\n");
      ASSERT_FALSE(r.ok());
      EXPECT_EQ(r.error().kind, ErrorKind::Configuration);
      for (const char* part : {"test.toml:2:", "render.embree_isa", "not offered by this CPU"}) {
        EXPECT_NE(r.error().message.find(part), std::string::npos) << r.error().message;
      }
      return;
    }
  }
}

TEST(UnitConfig, UnknownKeyIsRefused) {
  expectError(R"([lens_array]
count_x = 30
pich_mm = 5
)",
              {"test.toml:3:1: lens_array.pich_mm = 5: unknown key"});
  expectError("stray = 1\n", {"test.toml:1:1: stray = 1: unknown key"});
}

TEST(UnitConfig, UnknownTableIsRefused) {
  expectError(R"([lens_array]
count_x = 30

[lens_aray]
count_y = 30
)",
              {"test.toml:4:", "lens_aray: unknown table"});
  expectError("[mapping.extra]\nx = 1\n", {"test.toml:1:", "mapping.extra: unknown table"});
}

TEST(UnitConfig, WrongTypeIsRefused) {
  expectError(R"([panel]
width_px = 3840

[mapping]
near_mm = 500
scale = 3
)",
              {"test.toml:6:",
               "mapping.scale = 3: wrong type (an integer); allowed a string, one of \"fill\", "
               "\"paper\", \"fixed\""});
  expectError(
      "[lens_array]\ncount_x = 30.0\n",
      {"test.toml:2:", "lens_array.count_x = 30.0: wrong type (a float); allowed an integer"});
  expectError(
      "[lens_array]\npitch_mm = \"5\"\n",
      {"test.toml:2:", "lens_array.pitch_mm = \"5\": wrong type (a string); allowed a number"});
  expectError("[eia]\nbackground_rgb = [0, 0]\n",
              {"test.toml:2:",
               "eia.background_rgb = [0, 0]: wrong length (2 elements); allowed an array of 3 "
               "integers"});
  expectError("[eia]\nbackground_rgb = [0, 1.5, 0]\n",
              {"test.toml:2:", "eia.background_rgb[2] = 1.5: wrong type (a float)"});
  expectError("lens_array = 5\n",
              {"test.toml:1:", "lens_array = 5: wrong type (an integer); allowed a table"});
}

TEST(UnitConfig, UnknownChoiceIsRefused) {
  expectError("\n[render]\npickup = \"ortho\"\n",
              {"test.toml:3:", "render.pickup = \"ortho\"", "\"orthoscopic\", \"direct\""});
}

TEST(UnitConfig, OutOfRangeValueIsRefused) {
  expectError(R"(# comment
[lens_array]
pitch_mm = -5
)",
              {"test.toml:3:", "lens_array.pitch_mm = -5: out of range; allowed 0.1 .. 50 (mm)"});
  expectError("[lens_array]\ncount_y = 501\n",
              {"test.toml:2:", "lens_array.count_y = 501: out of range; allowed 1 .. 500"});
  expectError("[mapping]\nsmoothing = 1.0\n",
              {"test.toml:2:", "mapping.smoothing = 1.0: out of range; allowed 0 .. 0.999"});
  expectError("[mapping]\nfixed_scale = 0\n",
              {"test.toml:2:", "mapping.fixed_scale", "0.0001 .. 100"});
  expectError("[mapping]\nanchor_mm = [0, 0, -100]\n",
              {"test.toml:2:", "mapping.anchor_mm = [0, 0, -100]", "allowed > 0"});
  expectError("[mapping]\nnear_mm = nan\n", {"test.toml:2:", "mapping.near_mm = nan"});
  expectError("[eia]\nbackground_rgb = [0, 256, 0]\n",
              {"test.toml:2:", "eia.background_rgb[2] = 256", "0 .. 255"});
  expectError("[eia]\noffset_y_px = -2\n", {"test.toml:2:", "eia.offset_y_px = -2", "-1 .. 2160"});
  expectError("[render]\nthreads = 1000\n", {"test.toml:2:", "render.threads = 1000", "0 .. 256"});
}

TEST(UnitConfig, NearMustBeLessThanFar) {
  expectError(R"([mapping]
near_mm = 5000
far_mm = 4000
)",
              {"test.toml:3:", "mapping.near_mm = 5000", "mapping.far_mm = 4000"});
}

TEST(UnitConfig, BadPresetListIsRefused) {
  expectError(R"([[presets.plane]]
name = "near"
depth_mm = 30

[[presets.plane]]
name = "near"
depth_mm = 40
)",
              {"test.toml:6:", "presets.plane[2].name = \"near\"", "presets.plane[1]"});
  expectError(R"([presets]
start = 4
)",
              {"test.toml:2:", "presets.start = 4: out of range; allowed 1 .. 3"});
  expectError(R"([presets]
start = 2

[[presets.plane]]
name = "only"
depth_mm = 30
)",
              {"test.toml:2:", "presets.start = 2", "1 .. 1"});
  expectError("[[presets.plane]]\nname = \"a\"\ndepth_mm = 0\n",
              {"test.toml:3:", "presets.plane[1].depth_mm = 0", "non-zero"});
  expectError("[[presets.plane]]\nname = \"\"\ndepth_mm = 10\n",
              {"test.toml:2:", "presets.plane[1].name = \"\": must not be empty"});
  expectError("[[presets.plane]]\nname = \"a\"\n",
              {"test.toml:1:", "presets.plane[1].depth_mm: missing"});
  expectError("[[presets.plane]]\nname = \"a\"\ndepth_mm = 10\nfoo = 1\n",
              {"test.toml:4:", "presets.plane[1].foo = 1: unknown key"});
  expectError("[presets]\nplane = []\n", {"test.toml:2:", "presets.plane", "at least one"});
}

TEST(UnitConfig, ReplacedPresetListWithoutStartStartsAtFirstPlane) {
  const Result<UnitConfig> r = parse("[[presets.plane]]\nname = \"only\"\ndepth_mm = 30\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->presets.size(), 1u);
  EXPECT_EQ(r->start_preset, 0);
}

TEST(UnitConfig, EiaMustFitOnThePanel) {
  // 30 lenses x 28 px = 840 px from x = 3500 needs 4340 px > 3840.
  expectError(R"([eia]
pixels_per_lens = 28
offset_x_px = 3500
)",
              {"test.toml:3:", "eia.offset_x_px", "lens_array.count_x", "eia.pixels_per_lens",
               "panel.width_px", "840"});
  // 100 x 28 = 2800 px > 2160 rows.
  expectError(R"([lens_array]
count_y = 100
)",
              {"test.toml:2:", "vertically", "lens_array.count_y", "panel.height_px", "2800"});
  // Exact ratio: ceil(30 x 5 / 0.1796) = 836 px > 800.
  expectError(
      R"([panel]
width_px = 800
[eia]
pixels_per_lens = 0
)",
      {"test.toml:4:", "eia.pixels_per_lens", "panel.pixel_pitch_mm", "836", "panel.width_px"});
  // The same EIA fits exactly when the panel is as wide.
  const Result<UnitConfig> r = parse("[panel]\nwidth_px = 836\n[eia]\npixels_per_lens = 0\n");
  EXPECT_TRUE(r.ok()) << r.error().message;
}

TEST(UnitConfig, SyntaxErrorGivesLineAndColumn) {
  const Result<UnitConfig> r = parse(R"([lens_array]
count_x = 30
pitch_mm = = 5
)");
  ASSERT_FALSE(r.ok());
  // file:line:column: toml++'s description (the second '=' is at column 12).
  const std::string prefix = "test.toml:3:12: ";
  EXPECT_EQ(r.error().message.rfind(prefix, 0), 0u) << r.error().message;
  EXPECT_GT(r.error().message.size(), prefix.size() + 5) << r.error().message;
}

TEST(UnitConfig, MissingFileNamesThePath) {
  const std::filesystem::path missing = "/nonexistent/dir/lenslet.toml";
  const Result<UnitConfig> r = loadUnitConfig(missing);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(missing.string()), std::string::npos) << r.error().message;
}

TEST(UnitConfig, LoadedFileErrorsNameThePath) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::filesystem::path path = dir / "lenslet_config_test_bad.toml";
  {
    std::ofstream out(path);
    ASSERT_TRUE(out);
    out << "[lens_array]\n\npitch_mm = 500\n";
  }
  const Result<UnitConfig> r = loadUnitConfig(path);
  std::filesystem::remove(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(path.string() + ":3:12: lens_array.pitch_mm = 500"),
            std::string::npos)
      << r.error().message;
}

}  // namespace
}  // namespace lenslet

namespace lenslet {
namespace {

TEST(UnitConfig, ServiceSectionsAreRead) {
  const Result<UnitConfig> r = parse(R"(
[camera]
backend = "v4l2"
retry_initial_ms = 250
retry_max_ms = 4000
[camera.v4l2]
depth_device = "/dev/video0"
[camera.sim]
fps = 10
[display]
backend = "sim"
mirror = true
status_panel = false
[buttons]
backend = "gpiod"
[actions]
press = { a = "preset 3", b = "previous" }
long_press = { b = "freeze", c = "method" }
[service]
watchdog_frame_age_ms = 5000
status_interval_ms = 500
)");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const ServiceSpec& s = r->service;
  EXPECT_EQ(s.camera.backend, "v4l2");
  EXPECT_EQ(s.camera.tables, (std::vector<std::string>{"sim", "v4l2"}));
  EXPECT_EQ(s.camera_retry_initial_ms, 250);
  EXPECT_EQ(s.camera_retry_max_ms, 4000);
  EXPECT_EQ(s.display.backend, "sim");
  EXPECT_TRUE(s.mirror);
  EXPECT_FALSE(s.status_panel);
  EXPECT_EQ(s.buttons.backend, "gpiod");
  ASSERT_EQ(s.on_press.size(), 2u);
  EXPECT_EQ(s.on_press[0].button, "a");
  EXPECT_EQ(s.on_press[0].action.kind, UnitActionKind::SelectPreset);
  EXPECT_EQ(s.on_press[0].action.preset, 2);
  EXPECT_EQ(s.on_press[1].action.kind, UnitActionKind::PreviousPreset);
  ASSERT_EQ(s.on_long_press.size(), 2u);
  EXPECT_EQ(s.on_long_press[0].action.kind, UnitActionKind::Freeze);
  EXPECT_EQ(s.on_long_press[1].action.kind, UnitActionKind::ToggleMethod);
  EXPECT_EQ(s.watchdog_frame_age_ms, 5000);
  EXPECT_EQ(s.status_interval_ms, 500);
  // The backends' own tables reach them through the parsed document.
  ASSERT_NE(r->document, nullptr);
  EXPECT_EQ(r->document->at_path("camera.v4l2.depth_device").value_or(std::string()),
            "/dev/video0");
}

TEST(UnitConfig, BadActionsAreRefused) {
  expectError("[actions]\npress = { a = \"jump\" }\n",
              {"test.toml:2:", "actions.press.a = \"jump\": is not an action", "\"preset N\""});
  expectError("[actions]\npress = { a = \"preset 4\" }\n",
              {"test.toml:2:", "actions.press.a", "only 3 presets"});
  expectError("[actions]\npress = { a = \"preset 0\" }\n", {"is not an action"});
  expectError("[actions]\npress = { a = 3 }\n",
              {"actions.press.a = 3: wrong type (an integer); allowed a string"});
  expectError("[actions]\ntwist = { a = \"next\" }\n", {"actions.twist: unknown table"});
}

TEST(UnitConfig, DefaultPresetButtonsFollowAShorterPresetList) {
  const Result<UnitConfig> r = parse("[[presets.plane]]\nname = \"only\"\ndepth_mm = 40\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  for (const ButtonBinding& b : r->service.on_press) {
    EXPECT_NE(b.action.kind == UnitActionKind::SelectPreset && b.action.preset > 0, true)
        << b.button;
  }
}

TEST(UnitConfig, BadServiceValuesAreRefused) {
  expectError(
      "[camera]\nretry_initial_ms = 5000\nretry_max_ms = 1000\n",
      {"test.toml:3:", "camera.retry_max_ms = 1000: must be at least camera.retry_initial_ms"});
  expectError("[display]\nmirror = \"yes\"\n",
              {"display.mirror = \"yes\": wrong type (a string); allowed true or false"});
  expectError("[camera]\nbackend = \"\"\n", {"camera.backend = \"\": must not be empty"});
  expectError("[service]\nwatchdog_frame_age_ms = 10\n", {"service.watchdog_frame_age_ms"});
  expectError("[camera]\nbackend = 3\n",
              {"camera.backend = 3: wrong type (an integer); allowed a non-empty string"});
}

}  // namespace
}  // namespace lenslet

namespace lenslet {
namespace {

// The paper's profile beside the kiosk's defaults: its lateral scale, grid
// triangulation, whole range and no smoothing, the display unchanged.
TEST(Config, ThePapersProfileIsShippedBesideTheKioskDefaults) {
  const auto paper =
      loadUnitConfig(std::filesystem::path(LENSLET_SOURCE_DIR) / "config" / "paper.toml");
  ASSERT_TRUE(paper.ok()) << paper.error().message;
  EXPECT_EQ(paper->mapping.scale, ScaleMode::Paper);
  EXPECT_EQ(paper->mapping.far_mm, 4500.0);
  EXPECT_EQ(paper->mapping.smoothing, 0.0);
  EXPECT_EQ(paper->method, ModelMethod::Polygon);
  const UnitConfig kiosk;
  EXPECT_EQ(kiosk.method, ModelMethod::PolygonOutline);
  EXPECT_EQ(kiosk.mapping.scale, ScaleMode::Fill);
  EXPECT_EQ(kiosk.mapping.far_mm, 2000.0);
  EXPECT_GT(kiosk.mapping.smoothing, 0.0);
  EXPECT_EQ(paper->display.lenses_x, kiosk.display.lenses_x);
  EXPECT_EQ(paper->display.pixels_per_lens, kiosk.display.pixels_per_lens);
}

}  // namespace
}  // namespace lenslet

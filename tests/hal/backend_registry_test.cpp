#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/settings_reader.h"
#include "sim/hal/sim_backends.h"

namespace lenslet::hal {
namespace {

// toml::parse overloads on the source name's type; name the one we mean.
toml::table parseToml(std::string_view text, std::string source) {
  return toml::parse(text, std::move(source));
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Parses a settings file and hands out the table of one backend.
struct Settings {
  explicit Settings(const std::string& text) : root(parseToml(text, "unit.toml")) {}
  const toml::table* table(const char* kind, const char* name) const {
    const toml::table* t = root[kind][name].as_table();
    return t;
  }
  toml::table root;
};

TEST(HalRegistry, CreatesTheSimBackendsByName) {
  sim::registerSimBackends();
  sim::registerSimBackends();  // idempotent
  EXPECT_TRUE(contains(cameraBackends(), "sim"));
  EXPECT_TRUE(contains(displayBackends(), "sim"));
  EXPECT_TRUE(contains(buttonBackends(), "sim"));

  SimulatedClock clock;
  const BackendContext ctx{clock, nullptr, "", "", {}};
  Result<std::unique_ptr<DepthCamera>> camera = createCamera("sim", ctx);
  ASSERT_TRUE(camera.ok()) << camera.error().message;
  EXPECT_FALSE((*camera)->running());
  Result<std::unique_ptr<Display>> display = createDisplay("sim", ctx);
  ASSERT_TRUE(display.ok()) << display.error().message;
  ASSERT_FALSE((*display)->modes().empty());
  EXPECT_EQ((*display)->modes().front().name, "3840x2160@60");
  EXPECT_TRUE((*display)->modes().front().preferred);
  Result<std::unique_ptr<ButtonInput>> buttons = createButtons("sim", ctx);
  ASSERT_TRUE(buttons.ok()) << buttons.error().message;
}

TEST(HalRegistry, UnknownNameIsAnErrorListingTheKnownOnes) {
  sim::registerSimBackends();
  SimulatedClock clock;
  const BackendContext ctx{clock, nullptr, "", "", {}};
  Result<std::unique_ptr<DepthCamera>> camera = createCamera("kinect9", ctx);
  ASSERT_FALSE(camera.ok());
  EXPECT_NE(camera.error().message.find("'kinect9'"), std::string::npos);
  EXPECT_NE(camera.error().message.find("registered: "), std::string::npos);
  EXPECT_NE(camera.error().message.find("sim"), std::string::npos) << camera.error().message;
  Result<std::unique_ptr<Display>> display = createDisplay("hdmi", ctx);
  ASSERT_FALSE(display.ok());
  EXPECT_NE(display.error().message.find("sim"), std::string::npos);
  Result<std::unique_ptr<ButtonInput>> buttons = createButtons("", ctx);
  ASSERT_FALSE(buttons.ok());
  EXPECT_NE(buttons.error().message.find("sim"), std::string::npos);
}

TEST(HalRegistry, RegisteringANameTwiceIsAProgrammingError) {
  sim::registerSimBackends();
  EXPECT_THROW(
      registerCameraBackend("sim",
                            [](const BackendContext&) {
                              return Result<std::unique_ptr<DepthCamera>>(Error::device("unused"));
                            }),
      std::logic_error);
  EXPECT_THROW(registerDisplayBackend("", {}), std::logic_error);
}

TEST(HalRegistry, BackendSettingsErrorsNameFileLineAndKey) {
  sim::registerSimBackends();
  SimulatedClock clock;
  struct Case {
    const char* text;
    const char* kind;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"[camera.sim]\nfps = 30\nframerate = 25\n", "camera",
       "unit.toml:3:1: camera.sim.framerate = 25: unknown key"},
      {"[camera.sim]\n\nfps = 500\n", "camera",
       "unit.toml:3:7: camera.sim.fps = 500: out of range; allowed 1 .. 240"},
      {"[camera.sim]\nfps = \"fast\"\n", "camera",
       "unit.toml:2:7: camera.sim.fps = \"fast\": wrong type (a string); allowed a number"},
      {"[camera.sim]\nfaults = [\n  { kind = \"stall\", at_ms = 5, duration_ms = 10 },\n"
       "  { kind = \"melt\", at_ms = 5 },\n]\n",
       "camera",
       "unit.toml:4:12: camera.sim.faults[2].kind = \"melt\": not a choice; allowed \"stall\", "
       "\"repeat\", \"drop\", \"disconnect\""},
      {"[camera.sim]\nfaults = [{ kind = \"stall\", at_ms = 5 }]\n", "camera",
       "unit.toml:2:11: camera.sim.faults[1]: a stall needs duration_ms"},
      {"[camera.sim]\nfaults = [{ kind = \"drop\", at_ms = 5, count = 2, duration_ms = 3 }]\n",
       "camera",
       "unit.toml:2:64: camera.sim.faults[1].duration_ms = 3: applies to stall and disconnect "
       "only"},
      {"[camera.sim]\ngenerator = \"teapot\"\n", "camera",
       "unit.toml:2:13: camera.sim.generator = \"teapot\": must be a registered frame generator "
       "(kinect2, plane"},
      {"[camera.sim]\n[camera.sim.plane]\nwidth = 4\n", "camera",
       "unit.toml:3:9: camera.sim.plane.width = 4: out of range; allowed 8 .. 4096"},
      {"[display.sim]\nwidth = 640\ndump_every = 2\n", "display",
       "unit.toml:3:14: display.sim.dump_every = 2: needs dump_dir"},
      {"[display.sim]\nrefresh_hz = true\n", "display",
       "unit.toml:2:14: display.sim.refresh_hz = true: wrong type (a boolean); allowed a number in "
       "1 "
       ".. 240"},
      {"[buttons.sim]\nsettle_ms = 20\nbounce_ms = 25\n", "buttons",
       "unit.toml:3:13: buttons.sim.bounce_ms = 25: must be below settle_ms (20)"},
      {"[buttons.sim]\nbuttons = [\"next\", 3]\n", "buttons",
       "unit.toml:2:20: buttons.sim.buttons[2] = 3: wrong type (an integer); allowed a string"},
  };
  for (const Case& c : cases) {
    const Settings settings(c.text);
    const std::string path = std::string(c.kind) + ".sim";
    const BackendContext ctx{clock, settings.table(c.kind, "sim"), "unit.toml", path, {}};
    std::string message;
    if (std::string(c.kind) == "camera") {
      Result<std::unique_ptr<DepthCamera>> made = createCamera("sim", ctx);
      ASSERT_FALSE(made.ok()) << c.text;
      message = made.error().message;
    } else if (std::string(c.kind) == "display") {
      Result<std::unique_ptr<Display>> made = createDisplay("sim", ctx);
      ASSERT_FALSE(made.ok()) << c.text;
      message = made.error().message;
    } else {
      Result<std::unique_ptr<ButtonInput>> made = createButtons("sim", ctx);
      ASSERT_FALSE(made.ok()) << c.text;
      message = made.error().message;
    }
    EXPECT_EQ(message.rfind(c.expect, 0), 0u) << "got: " << message << "\nwant: " << c.expect;
  }
}

TEST(HalRegistry, ValidSettingsAreApplied) {
  sim::registerSimBackends();
  SimulatedClock clock;
  const Settings settings(
      "[display.sim]\nwidth = 640\nheight = 360\nrefresh_hz = 30\n"
      "[buttons.sim]\nbuttons = [\"preset1\", \"preset2\", \"preset3\", \"next\", \"mode\"]\n");
  const BackendContext display_ctx{
      clock, settings.table("display", "sim"), "unit.toml", "display.sim", {}};
  Result<std::unique_ptr<Display>> display = createDisplay("sim", display_ctx);
  ASSERT_TRUE(display.ok()) << display.error().message;
  EXPECT_EQ((*display)->modes().front().name, "640x360@30");
  const BackendContext buttons_ctx{
      clock, settings.table("buttons", "sim"), "unit.toml", "buttons.sim", {}};
  Result<std::unique_ptr<ButtonInput>> buttons = createButtons("sim", buttons_ctx);
  ASSERT_TRUE(buttons.ok()) << buttons.error().message;
  EXPECT_EQ((*buttons)->buttonNames(),
            (std::vector<std::string>{"preset1", "preset2", "preset3", "next", "mode"}));
}

TEST(HalSettingsReader, AbsentTableKeepsDefaultsAndReportsTheFirstProblem) {
  SettingsReader none(nullptr, "x.toml", "a.b");
  int64_t v = 7;
  none.integer("n", int64_t{0}, int64_t{10}, v);
  EXPECT_EQ(v, 7);
  EXPECT_TRUE(none.finish().ok());

  const toml::table root = parseToml("[a.b]\nn = 11\nm = \"x\"\n", "x.toml");
  SettingsReader reader(root["a"]["b"].as_table(), "x.toml", "a.b");
  reader.integer("n", int64_t{0}, int64_t{10}, v);
  bool flag = false;
  reader.boolean("m", flag);  // a second problem: the first one wins
  const Status status = reader.finish();
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.error().message, "x.toml:2:5: a.b.n = 11: out of range; allowed 0 .. 10");
  EXPECT_EQ(v, 7);
}

}  // namespace
}  // namespace lenslet::hal

namespace lenslet::hal {
namespace {

TEST(HalRegistry, ProbesReportWhatEachBackendSees) {
  registerCameraProbe("probe-test-a", [] {
    return std::vector<CameraInfo>{
        {"probe-test-a", "Test camera", "serial-1", "1.0", {"depth"}, ""}};
  });
  registerCameraProbe("probe-test-b", [] {
    return std::vector<CameraInfo>{{"probe-test-b", "Test camera", "/dev/x", "", {}, "busy"}};
  });
  EXPECT_THROW(registerCameraProbe("probe-test-a", [] { return std::vector<CameraInfo>{}; }),
               std::logic_error);
  EXPECT_THROW(registerCameraProbe("", [] { return std::vector<CameraInfo>{}; }), std::logic_error);
  const auto found = probeCameras();
  const auto a = std::find_if(found.begin(), found.end(), [](const CameraInfo& info) {
    return info.backend == "probe-test-a";
  });
  const auto b = std::find_if(found.begin(), found.end(), [](const CameraInfo& info) {
    return info.backend == "probe-test-b";
  });
  ASSERT_NE(a, found.end());
  ASSERT_NE(b, found.end());
  EXPECT_EQ(a->id, "serial-1");
  EXPECT_EQ(b->problem, "busy");
  EXPECT_LT(a - found.begin(), b - found.begin());  // by backend name
}

}  // namespace
}  // namespace lenslet::hal

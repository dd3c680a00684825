// The GPIO buttons backend (hal/gpio/) on a fake of the line boundary,
// driven on the simulated clock.

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/buttons.h"
#include "hal/clock.h"
#include "hal/gpio/gpio_backend.h"
#include "hal/gpio/gpio_buttons.h"
#include "hal/gpio/gpio_lines.h"
#include "hal/gpio/libgpiod_lines.h"
#include "hal/unique_fd.h"
#include "tests/support/fake_gpio_lines.h"
#include "tests/support/log_capture.h"

namespace lenslet::hal::gpio {
namespace {

using lenslet::testing::FakeGpioLines;
using lenslet::testing::LogCapture;

constexpr int64_t kT0 = 10 * kNsPerSecond;
// The fake kernel's clock runs this far ahead of the buttons' clock.
constexpr int64_t kDeviceAhead = 5 * kNsPerSecond + 123'456'789;
constexpr int64_t kNsPerUs = 1000;

toml::table parseToml(std::string_view text, std::string source) {
  return toml::parse(text, std::move(source));
}

// "next press @100" (ms after kT0; "+N ns" if not a whole ms).
std::string describe(const ButtonEvent& e) {
  const int64_t t = e.timestamp_ns - kT0;
  std::string out = e.button + " " + toString(e.action) + " @" + std::to_string(t / kNsPerMs);
  if (t % kNsPerMs != 0) {
    out += " +" + std::to_string(t % kNsPerMs) + " ns";
  }
  return out;
}

LineAddress named(const std::string& name) {
  return LineAddress{name, "", 0};
}

LineAddress at(const std::string& chip, unsigned offset) {
  return LineAddress{"", chip, offset};
}

// One electrical change of a line, at kT0 + at_us.
struct Drive {
  int64_t at_us;
  std::string chip;
  unsigned offset;
  bool high;
};

class HalGpioButtons : public ::testing::Test {
 protected:
  void SetUp() override {
    lines->addChip("gpiochip0", 32);
    lines->nameLine("gpiochip0", 5, "BUTTON_1");
    lines->nameLine("gpiochip0", 21, "LED_2");
    lines->addChip("gpiochip1", 8, true, "pinctrl-aux");
    lines->addChip("gpiochip2", 4, /*supports_bias=*/false);
  }

  GpioButtonsOptions options(std::vector<GpioButtonLine> buttons) {
    GpioButtonsOptions o;
    o.buttons = std::move(buttons);
    return o;
  }

  std::vector<std::string> drain(ButtonInput& buttons) {
    std::vector<std::string> out;
    while (std::optional<ButtonEvent> e = buttons.take()) {
      out.push_back(describe(*e));
    }
    EXPECT_FALSE(isReadable(buttons.eventFd()));
    return out;
  }

  // The event loop, 1 ms at a time: applies the drives that are due (each
  // stamped with its own device time), then drains the buttons if readable.
  std::vector<std::string> run(ButtonInput& buttons, std::vector<Drive> script, int64_t until_ms) {
    std::stable_sort(script.begin(), script.end(),
                     [](const Drive& a, const Drive& b) { return a.at_us < b.at_us; });
    std::vector<std::string> out;
    size_t next = 0;
    while (clock.nowNs() < kT0 + until_ms * kNsPerMs) {
      clock.advanceBy(kNsPerMs);
      for (; next < script.size() && kT0 + script[next].at_us * kNsPerUs <= clock.nowNs(); ++next) {
        const Drive& d = script[next];
        lines->drive(d.chip, d.offset, d.high, kT0 + d.at_us * kNsPerUs + kDeviceAhead);
      }
      if (isReadable(buttons.eventFd())) {
        for (std::string& s : drain(buttons)) {
          out.push_back(std::move(s));
        }
      }
    }
    return out;
  }

  SimulatedClock clock{kT0};
  std::shared_ptr<FakeGpioLines> lines = std::make_shared<FakeGpioLines>(clock, kDeviceAhead);
  // What the buttons warned of, through the category "gpio".
  std::vector<std::string> warnings() const { return log.messages("gpio"); }
  LogCapture log;
};

// Pressing an active-low button pulls the line low.
Drive press(int64_t at_us, const std::string& chip, unsigned offset) {
  return Drive{at_us, chip, offset, false};
}
Drive release(int64_t at_us, const std::string& chip, unsigned offset) {
  return Drive{at_us, chip, offset, true};
}

TEST_F(HalGpioButtons, LinesByNameAndByChipOffsetOrLabel) {
  GpioButtons buttons(clock, lines,
                      options({{"preset1", named("BUTTON_1"), {}},
                               {"next", at("gpiochip1", 3), {}},
                               {"mode", at("pinctrl-aux", 6), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(lines->consumer("gpiochip0", 5), "lenslet");
  EXPECT_EQ(lines->consumer("gpiochip1", 3), "lenslet");
  EXPECT_EQ(lines->consumer("gpiochip1", 6), "lenslet");
  EXPECT_EQ(lines->consumer("gpiochip0", 3), "");
  const std::vector<std::string> events =
      run(buttons,
          {press(100'000, "gpiochip0", 5), release(200'000, "gpiochip0", 5),
           press(300'000, "gpiochip1", 3), release(400'000, "gpiochip1", 3),
           press(500'000, "gpiochip1", 6), release(600'000, "gpiochip1", 6)},
          800);
  EXPECT_EQ(events, (std::vector<std::string>{"preset1 press @100", "preset1 release @200",
                                              "next press @300", "next release @400",
                                              "mode press @500", "mode release @600"}));
  buttons.stop();
  EXPECT_EQ(lines->consumer("gpiochip0", 5), "");
  EXPECT_EQ(lines->consumer("gpiochip1", 3), "");
}

TEST_F(HalGpioButtons, RequestsBothEdgesWithActiveLowAndBias) {
  lines->drive("gpiochip0", 18, false);  // the active-high button's idle level on a pull-down
  GpioButtons buttons(clock, lines,
                      options({{"next", at("gpiochip0", 17), {}},
                               {"mode", at("gpiochip0", 18), InputConfig{false, Bias::PullDown}}}));
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(lines->inputConfig("gpiochip0", 17), (InputConfig{true, Bias::PullUp}));
  EXPECT_EQ(lines->inputConfig("gpiochip0", 18), (InputConfig{false, Bias::PullDown}));
  EXPECT_TRUE(warnings().empty());
  // The active-high button is pressed by driving its line high.
  EXPECT_EQ(
      run(buttons, {Drive{100'000, "gpiochip0", 18, true}, press(200'000, "gpiochip0", 17)}, 300),
      (std::vector<std::string>{"mode press @100", "next press @200"}));
}

TEST_F(HalGpioButtons, ABouncingPressAndReleaseGiveOneEventEach) {
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  // Contact bounce: several edges within the 20 ms settle time.
  const std::vector<std::string> events =
      run(buttons,
          {press(100'000, "gpiochip0", 17), release(100'400, "gpiochip0", 17),
           press(100'900, "gpiochip0", 17), release(103'500, "gpiochip0", 17),
           press(108'000, "gpiochip0", 17), release(300'000, "gpiochip0", 17),
           press(300'300, "gpiochip0", 17), release(300'800, "gpiochip0", 17)},
          600);
  EXPECT_EQ(events, (std::vector<std::string>{"next press @100", "next release @300"}));
  EXPECT_EQ(buttons.stats().raw_edges, 8u);
}

TEST_F(HalGpioButtons, TimestampsAreTheKernelsOnTheButtonsClock) {
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  // Edges stamped 100.25 ms and 140 ms; the loop only looks at 400 ms.
  lines->drive("gpiochip0", 17, false, kT0 + 100'250'000 + kDeviceAhead);
  lines->drive("gpiochip0", 17, true, kT0 + 140 * kNsPerMs + kDeviceAhead);
  clock.advanceTo(kT0 + 400 * kNsPerMs);
  EXPECT_EQ(drain(buttons),
            (std::vector<std::string>{"next press @100 +250000 ns", "next release @140"}));
}

TEST_F(HalGpioButtons, AHoldPastTheLongPressTimeGivesOneLongPress) {
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  const std::vector<std::string> events =
      run(buttons, {press(100'000, "gpiochip0", 17), release(2'500'000, "gpiochip0", 17)}, 3000);
  EXPECT_EQ(events, (std::vector<std::string>{"next press @100", "next long-press @1100",
                                              "next release @2500"}));
}

TEST_F(HalGpioButtons, TwoButtonsInterleaved) {
  GpioButtons buttons(
      clock, lines,
      options({{"preset1", named("BUTTON_1"), {}}, {"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  const std::vector<std::string> events =
      run(buttons,
          {press(100'000, "gpiochip0", 17), press(150'000, "gpiochip0", 5),
           release(151'000, "gpiochip0", 5),  // bounce
           press(152'000, "gpiochip0", 5), release(200'000, "gpiochip0", 17),
           release(1'300'000, "gpiochip0", 5)},
          1500);
  EXPECT_EQ(events,
            (std::vector<std::string>{"next press @100", "preset1 press @150", "next release @200",
                                      "preset1 long-press @1150", "preset1 release @1300"}));
}

TEST_F(HalGpioButtons, AButtonHeldAtStartIsPressedFromTheStart) {
  lines->drive("gpiochip0", 17, false);  // held before the line is ours
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_TRUE(isReadable(buttons.eventFd()));
  EXPECT_EQ(
      run(buttons, {release(1'200'000, "gpiochip0", 17)}, 1500),
      (std::vector<std::string>{"next press @0", "next long-press @1000", "next release @1200"}));
}

TEST_F(HalGpioButtons, ABiasedButtonReadingPressedAtStartIsWarnedAbout) {
  lines->drive("gpiochip0", 17, false);  // pressed, or floating low: the same reading
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  ASSERT_EQ(warnings().size(), 1u);
  EXPECT_EQ(warnings()[0],
            "button 'next' on gpiochip0:17 reads pressed at start: held, stuck, or floating (a "
            "chip that cannot bias may accept the pull-up request without applying it; fit an "
            "external pull-up resistor if it reads pressed while released)");
}

TEST_F(HalGpioButtons, ABusyLineIsAClearErrorAndNothingStaysRequested) {
  lines->holdLine("gpiochip0", 17, "foo");
  GpioButtons buttons(
      clock, lines,
      options({{"preset1", named("BUTTON_1"), {}}, {"next", at("gpiochip0", 17), {}}}));
  const Status started = buttons.start();
  ASSERT_FALSE(started.ok());
  EXPECT_EQ(started.error().message, "button 'next': gpiochip0:17: busy (used by 'foo')");
  EXPECT_FALSE(buttons.running());
  EXPECT_EQ(lines->consumer("gpiochip0", 5), "");  // preset1 was released again
  EXPECT_EQ(lines->consumer("gpiochip0", 17), "foo");
  EXPECT_FALSE(isReadable(buttons.eventFd()));
}

TEST_F(HalGpioButtons, MissingLinesAreErrorsNamingThem) {
  {
    GpioButtons buttons(clock, lines, options({{"next", named("NO_SUCH"), {}}}));
    const Status started = buttons.start();
    ASSERT_FALSE(started.ok());
    EXPECT_EQ(started.error().message, "button 'next': no GPIO line named 'NO_SUCH' on any chip");
  }
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip1", 8), {}}}));
  const Status started = buttons.start();
  ASSERT_FALSE(started.ok());
  EXPECT_EQ(started.error().message, "button 'next': gpiochip1:8: no such line (gpiochip1 has 8)");
}

TEST_F(HalGpioButtons, BiasRefusedFallsBackWithAWarningAndStillWorks) {
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip2", 1), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(lines->requestLog(), (std::vector<std::string>{"input gpiochip2:1 pull-up active-low",
                                                           "input gpiochip2:1 as-is active-low"}));
  EXPECT_EQ(lines->inputConfig("gpiochip2", 1), (InputConfig{true, Bias::AsIs}));
  ASSERT_EQ(warnings().size(), 1u);
  EXPECT_EQ(warnings()[0],
            "button 'next' on gpiochip2:1: the chip refuses bias pull-up; using the line without "
            "bias (fit an external pull-up resistor)");
  EXPECT_EQ(run(buttons, {press(100'000, "gpiochip2", 1), release(200'000, "gpiochip2", 1)}, 300),
            (std::vector<std::string>{"next press @100", "next release @200"}));
}

TEST_F(HalGpioButtons, AnOverflowingKernelFifoStillEndsInTheRightState) {
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  clock.advanceTo(kT0 + 110 * kNsPerMs);
  // 41 edges 100 us apart before the loop reads: the fifo keeps the first
  // 16, which end released; the line ends pressed (low).
  bool high = true;
  for (int k = 0; k < 41; ++k) {
    high = !high;
    lines->drive("gpiochip0", 17, high, kT0 + 100 * kNsPerMs + k * 100 * kNsPerUs + kDeviceAhead);
  }
  ASSERT_FALSE(high);
  EXPECT_EQ(lines->queuedEvents("gpiochip0", 17), FakeGpioLines::kFifoSize);
  EXPECT_EQ(run(buttons, {release(500'000, "gpiochip0", 17)}, 700),
            (std::vector<std::string>{"next press @100", "next release @500"}));
}

TEST_F(HalGpioButtons, ALineThatFailsIsDroppedWithAWarning) {
  GpioButtons buttons(
      clock, lines,
      options({{"preset1", named("BUTTON_1"), {}}, {"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  lines->breakLine("gpiochip0", 17, "No such device");
  // drain() checks that the broken line's fd no longer keeps eventFd() readable.
  EXPECT_EQ(run(buttons, {press(100'000, "gpiochip0", 5), release(200'000, "gpiochip0", 5)}, 300),
            (std::vector<std::string>{"preset1 press @100", "preset1 release @200"}));
  ASSERT_EQ(warnings().size(), 1u);
  EXPECT_EQ(warnings()[0],
            "button 'next': gpiochip0:17: No such device; no longer watching the line");
}

TEST_F(HalGpioButtons, StopReleasesAndARestartWorks) {
  GpioButtons buttons(clock, lines, options({{"next", at("gpiochip0", 17), {}}}));
  ASSERT_TRUE(buttons.start().ok());
  lines->drive("gpiochip0", 17, false);
  buttons.stop();
  EXPECT_FALSE(lines->inputConfig("gpiochip0", 17).has_value());
  EXPECT_FALSE(buttons.take().has_value());
  lines->drive("gpiochip0", 17, true);
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(run(buttons, {press(100'000, "gpiochip0", 17)}, 300),
            (std::vector<std::string>{"next press @100"}));
}

// LEDs: preset 1 on gpiochip0:20, preset 2 on LED_2 (gpiochip0:21, wired
// active-low), preset 3 on gpiochip0:22.
class HalGpioLeds : public HalGpioButtons {
 protected:
  GpioButtonsOptions withLeds() {
    GpioButtonsOptions o = options({{"next", at("gpiochip0", 17), {}}});
    o.leds = {{0, at("gpiochip0", 20), false},
              {1, named("LED_2"), true},
              {2, at("gpiochip0", 22), false}};
    return o;
  }
  // Lit LEDs, from the electrical levels.
  std::vector<bool> lit() const {
    return {lines->isHigh("gpiochip0", 20), !lines->isHigh("gpiochip0", 21),
            lines->isHigh("gpiochip0", 22)};
  }
};

TEST_F(HalGpioLeds, ShowActivePresetLightsThatLedOnly) {
  GpioButtons buttons(clock, lines, withLeds());
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(lit(), (std::vector<bool>{false, false, false}));
  EXPECT_TRUE(lines->outputHigh("gpiochip0", 21).has_value());
  ASSERT_TRUE(buttons.showActivePreset(1).ok());
  EXPECT_EQ(lit(), (std::vector<bool>{false, true, false}));
  ASSERT_TRUE(buttons.showActivePreset(2).ok());
  EXPECT_EQ(lit(), (std::vector<bool>{false, false, true}));
  ASSERT_TRUE(buttons.showActivePreset(std::nullopt).ok());
  EXPECT_EQ(lit(), (std::vector<bool>{false, false, false}));
  ASSERT_TRUE(buttons.showActivePreset(7).ok());  // no LED: all dark
  EXPECT_EQ(lit(), (std::vector<bool>{false, false, false}));
}

TEST_F(HalGpioLeds, APresetShownWhileStoppedIsLitAtStartAndStopDarkens) {
  GpioButtons buttons(clock, lines, withLeds());
  ASSERT_TRUE(buttons.showActivePreset(0).ok());
  EXPECT_FALSE(lines->outputHigh("gpiochip0", 20).has_value());  // not ours yet
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(lit(), (std::vector<bool>{true, false, false}));
  buttons.stop();
  EXPECT_EQ(lit(), (std::vector<bool>{false, false, false}));
  EXPECT_EQ(lines->consumer("gpiochip0", 20), "");
}

TEST_F(HalGpioLeds, ABusyLedLineFailsTheStartAndAFailedWriteIsReturned) {
  lines->holdLine("gpiochip0", 21, "foo");
  {
    GpioButtons buttons(clock, lines, withLeds());
    const Status started = buttons.start();
    ASSERT_FALSE(started.ok());
    EXPECT_EQ(started.error().message,
              "LED of preset 2: gpiochip0:21 (LED_2): busy (used by 'foo')");
    EXPECT_EQ(lines->consumer("gpiochip0", 17), "");
    EXPECT_EQ(lines->consumer("gpiochip0", 20), "");
  }
  lines->holdLine("gpiochip0", 21, "");
  GpioButtons buttons(clock, lines, withLeds());
  ASSERT_TRUE(buttons.start().ok());
  lines->breakLine("gpiochip0", 20, "No such device");
  const Status shown = buttons.showActivePreset(2);
  ASSERT_FALSE(shown.ok());
  EXPECT_EQ(shown.error().message, "LED of preset 1: gpiochip0:20: No such device");
  EXPECT_EQ(lit(), (std::vector<bool>{false, false, true}));  // the others still set
}

// Settings.

class HalGpioSettings : public HalGpioButtons {
 protected:
  Result<GpioButtonsOptions> parse(std::string_view text) {
    root = parseToml(text, "unit.toml");
    const BackendContext ctx{
        clock, root["buttons"]["gpiod"].as_table(), "unit.toml", "buttons.gpiod", {}};
    return parseGpioButtonsSettings(ctx);
  }
  toml::table root;
};

TEST_F(HalGpioSettings, AFullTable) {
  const Result<GpioButtonsOptions> parsed = parse(R"([buttons.gpiod]
settle_ms = 30
long_press_ms = 800
consumer = "kiosk"

[[buttons.gpiod.line]]
button = "preset1"
line = "BUTTON_1"

[[buttons.gpiod.line]]
button = "next"
chip = "gpiochip0"
offset = 17
active_low = false
bias = "pull-down"

[[buttons.gpiod.led]]
preset = 2
line = "LED_2"
active_low = true
)");
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  const GpioButtonsOptions& o = *parsed;
  EXPECT_EQ(o.debounce.settle_ns, 30 * kNsPerMs);
  EXPECT_EQ(o.debounce.long_press_ns, 800 * kNsPerMs);
  EXPECT_EQ(o.consumer, "kiosk");
  ASSERT_EQ(o.buttons.size(), 2u);
  EXPECT_EQ(o.buttons[0].button, "preset1");
  EXPECT_EQ(o.buttons[0].line, named("BUTTON_1"));
  EXPECT_EQ(o.buttons[0].input, (InputConfig{true, Bias::PullUp}));
  EXPECT_EQ(o.buttons[1].line, at("gpiochip0", 17));
  EXPECT_EQ(o.buttons[1].input, (InputConfig{false, Bias::PullDown}));
  ASSERT_EQ(o.leds.size(), 1u);
  EXPECT_EQ(o.leds[0].preset, 1u);  // 0-based
  EXPECT_EQ(o.leds[0].line, named("LED_2"));
  EXPECT_TRUE(o.leds[0].active_low);
}

TEST_F(HalGpioSettings, ErrorsNameFileLineAndKey) {
  struct Case {
    const char* body;  // after "[buttons.gpiod]\n", so the body starts at line 2
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\n"
       "[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L2\"\n",
       "unit.toml:6:10: buttons.gpiod.line[2].button = \"a\": button 'a' is already on "
       "buttons.gpiod.line[1]"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nchip = \"gpiochip0\"\noffset = 3\n"
       "[[buttons.gpiod.line]]\nbutton = \"b\"\nchip = \"gpiochip0\"\noffset = 3\n",
       "unit.toml:8:8: buttons.gpiod.line[2].chip = \"gpiochip0\": line 'gpiochip0:3' is already "
       "used by buttons.gpiod.line[1]"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\n"
       "[[buttons.gpiod.led]]\npreset = 1\nline = \"L1\"\n",
       "unit.toml:7:8: buttons.gpiod.led[1].line = \"L1\": line 'L1' is already used by "
       "buttons.gpiod.line[1]"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\npull = \"up\"\n",
       "unit.toml:5:1: buttons.gpiod.line[1].pull = \"up\": unknown key"},
      {"colour = 1\n[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\n",
       "unit.toml:2:1: buttons.gpiod.colour = 1: unknown key"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\n",
       "unit.toml:2:1: buttons.gpiod.line[1]: needs line = \"<line name>\", or chip = "
       "\"<gpiochip name>\" and offset = <n>"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nchip = \"gpiochip0\"\n",
       "unit.toml:4:8: buttons.gpiod.line[1].chip = \"gpiochip0\": needs offset = <line number on "
       "the chip> "
       "beside it"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\noffset = 4\n",
       "unit.toml:4:10: buttons.gpiod.line[1].offset = 4: needs chip = \"<gpiochip name>\" beside "
       "it"},
      {"[[buttons.gpiod.line]]\nline = \"L1\"\n",
       "unit.toml:2:1: buttons.gpiod.line[1]: needs button = \"<name>\""},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\nbias = \"up\"\n",
       "unit.toml:5:8: buttons.gpiod.line[1].bias = \"up\": not a choice; allowed \"pull-up\", "
       "\"pull-down\", \"disable\", \"as-is\""},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\nchip = \"gpiochip0\"\n",
       "unit.toml:5:8: buttons.gpiod.line[1].chip = \"gpiochip0\": give line = \"<name>\" or chip "
       "and offset, "
       "not both"},
      {"settle_ms = 50\nlong_press_ms = 40\n[[buttons.gpiod.line]]\nbutton = \"a\"\nline = "
       "\"L1\"\n",
       "unit.toml:3:17: buttons.gpiod.long_press_ms = 40: must be above settle_ms (50)"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\n"
       "[[buttons.gpiod.led]]\npreset = 1\nline = \"L2\"\n"
       "[[buttons.gpiod.led]]\npreset = 1\nline = \"L3\"\n",
       "unit.toml:9:10: buttons.gpiod.led[2].preset = 1: preset 1 already has an LED on "
       "buttons.gpiod.led[1]"},
      {"[[buttons.gpiod.line]]\nbutton = \"a\"\nline = \"L1\"\n"
       "[[buttons.gpiod.led]]\npreset = 0\nline = \"L2\"\n",
       "unit.toml:6:10: buttons.gpiod.led[1].preset = 0: out of range; allowed 1 .. 100"},
      {"settle_ms = 20\n",
       "unit.toml:1:1: buttons.gpiod: needs at least one [[buttons.gpiod.line]] table"},
  };
  for (const Case& c : cases) {
    const std::string text = std::string("[buttons.gpiod]\n") + c.body;
    const Result<GpioButtonsOptions> parsed = parse(text);
    ASSERT_FALSE(parsed.ok()) << text;
    EXPECT_EQ(parsed.error().message.rfind(c.expect, 0), 0u)
        << "got:  " << parsed.error().message << "\nwant: " << c.expect;
  }
}

TEST_F(HalGpioSettings, TheFactoryBuildsWorkingButtonsOnTheGivenLines) {
  root = parseToml(R"([buttons.gpiod]
settle_ms = 10
[[buttons.gpiod.line]]
button = "next"
chip = "gpiochip0"
offset = 17
[[buttons.gpiod.led]]
preset = 1
chip = "gpiochip0"
offset = 20
)",
                   "unit.toml");
  const BackendContext ctx{
      clock, root["buttons"]["gpiod"].as_table(), "unit.toml", "buttons.gpiod", {}};
  Result<std::unique_ptr<ButtonInput>> made = GpioButtons::create(ctx, lines);
  ASSERT_TRUE(made.ok()) << made.error().message;
  ButtonInput& buttons = **made;
  EXPECT_EQ(buttons.buttonNames(), (std::vector<std::string>{"next"}));
  EXPECT_EQ(buttons.debounceConfig().settle_ns, 10 * kNsPerMs);
  ASSERT_TRUE(buttons.start().ok());
  ASSERT_TRUE(buttons.showActivePreset(0).ok());
  EXPECT_EQ(lines->outputHigh("gpiochip0", 20), std::optional<bool>(true));
  EXPECT_EQ(run(buttons, {press(100'000, "gpiochip0", 17), release(200'000, "gpiochip0", 17)}, 300),
            (std::vector<std::string>{"next press @100", "next release @200"}));
}

// The real libgpiod path, as far as a machine without these lines can go:
// the registered "gpiod" backend parses its settings, and start() names
// the line it cannot find.
TEST(HalGpioLibgpiod, TheRegisteredBackendNamesALineItCannotFind) {
  registerGpiodBackend();
  registerGpiodBackend();  // idempotent
  SimulatedClock clock;
  const toml::table root = parseToml(R"([buttons.gpiod]
[[buttons.gpiod.line]]
button = "next"
line = "LENSLET_TEST_NO_SUCH_LINE"
)",
                                     "unit.toml");
  const BackendContext ctx{
      clock, root["buttons"]["gpiod"].as_table(), "unit.toml", "buttons.gpiod", {}};
  const std::vector<std::string> names = buttonBackends();
  EXPECT_NE(std::find(names.begin(), names.end(), "gpiod"), names.end());
  Result<std::unique_ptr<ButtonInput>> made = createButtons("gpiod", ctx);
  ASSERT_TRUE(made.ok()) << made.error().message;
  const Status started = (*made)->start();
  ASSERT_FALSE(started.ok());
  EXPECT_EQ(started.error().message.rfind("button 'next': no GPIO line named "
                                          "'LENSLET_TEST_NO_SUCH_LINE' on any chip",
                                          0),
            0u)
      << started.error().message;
  EXPECT_FALSE((*made)->running());
}

TEST(HalGpioLibgpiod, AChipThatIsNotThereIsNamedAndEventsUseTheSteadyClock) {
  LibgpiodLines lines;
  LineFault fault = LineFault::None;
  const Result<std::unique_ptr<GpioLine>> line =
      lines.requestInput(at("lenslet-test-no-such-chip", 3), InputConfig{}, "lenslet", &fault);
  ASSERT_FALSE(line.ok());
  EXPECT_EQ(line.error().message.rfind("lenslet-test-no-such-chip: cannot open the GPIO chip", 0),
            0u)
      << line.error().message;
  EXPECT_NE(fault, LineFault::None);
  // The kernel stamps events on CLOCK_MONOTONIC, which SteadyClock reads.
  SteadyClock steady;
  const int64_t before = steady.nowNs();
  const int64_t now = lines.eventClockNowNs();
  const int64_t after = steady.nowNs();
  EXPECT_LE(before, now);
  EXPECT_LE(now, after);
}

}  // namespace
}  // namespace lenslet::hal::gpio

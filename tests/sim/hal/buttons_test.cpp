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
#include "hal/unique_fd.h"
#include "sim/hal/sim_backends.h"
#include "sim/hal/sim_buttons.h"

namespace lenslet::sim {
namespace {

using hal::ButtonAction;
using hal::kNsPerMs;

// toml::parse overloads on the source name's type; name the one we mean.
toml::table parseToml(std::string_view text, std::string source) {
  return toml::parse(text, std::move(source));
}

std::vector<ButtonScriptEvent> script(const std::string& text) {
  Result<std::vector<ButtonScriptEvent>> parsed = parseButtonScript(text, "test");
  EXPECT_TRUE(parsed.ok()) << parsed.error().message;
  return parsed.ok() ? parsed.value() : std::vector<ButtonScriptEvent>{};
}

std::string describe(const hal::ButtonEvent& e) {
  return e.button + " " + hal::toString(e.action) + " @" +
         std::to_string(e.timestamp_ns / kNsPerMs);
}

std::vector<std::string> drain(hal::ButtonInput& buttons) {
  std::vector<std::string> out;
  while (std::optional<hal::ButtonEvent> e = buttons.take()) {
    out.push_back(describe(*e));
  }
  EXPECT_FALSE(hal::isReadable(buttons.eventFd()));
  return out;
}

// The event loop: poll, and drain when readable, 1 ms at a time.
std::vector<std::string> followTo(hal::SimulatedClock& clock, hal::ButtonInput& buttons,
                                  int64_t t) {
  std::vector<std::string> out;
  while (clock.nowNs() < t) {
    clock.advanceTo(std::min(t, clock.nowNs() + kNsPerMs));
    if (hal::isReadable(buttons.eventFd())) {
      for (std::string& s : drain(buttons)) {
        out.push_back(std::move(s));
      }
    }
  }
  return out;
}

TEST(SimHalButtonScript, ParsesEventsCommentsAndBlankLines) {
  const std::vector<ButtonScriptEvent> events = script(
      "# a comment\n"
      "100 press next\n"
      "\n"
      "  250   release   next   # trailing comment\n"
      "250 press preset1\n"
      "900 release preset1");
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].at_ns, 100 * kNsPerMs);
  EXPECT_TRUE(events[0].press);
  EXPECT_EQ(events[0].button, "next");
  EXPECT_EQ(events[0].line, 2);
  EXPECT_EQ(events[1].at_ns, 250 * kNsPerMs);
  EXPECT_FALSE(events[1].press);
  EXPECT_EQ(events[1].line, 4);
  EXPECT_EQ(events[3].button, "preset1");
  EXPECT_EQ(events[3].line, 6);
  EXPECT_TRUE(script("").empty());
}

TEST(SimHalButtonScript, ErrorsNameTheLine) {
  struct Case {
    const char* text;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"100 press next\n200 push next\n",
       "s.txt:2: the action must be press or release, not 'push'"},
      {"100 press\n",
       "s.txt:1: expected '<milliseconds> press|release <button>', found '100 press'"},
      {"\n\nsoon press next\n", "s.txt:3: 'soon' is not a time in milliseconds"},
      {"-5 press next\n", "s.txt:1: '-5' is not a time in milliseconds"},
      {"100 press a\n50 release a\n", "s.txt:2: time 50 ms is before 100 ms (line 1)"},
      {"100 press a\n200 press a\n", "s.txt:2: 'a' is already pressed (line 1)"},
      {"100 release a\n", "s.txt:1: 'a' is released but not pressed"},
      {"100 press a extra\n", "s.txt:1: expected"},
  };
  for (const Case& c : cases) {
    Result<std::vector<ButtonScriptEvent>> parsed = parseButtonScript(c.text, "s.txt");
    ASSERT_FALSE(parsed.ok()) << c.text;
    EXPECT_EQ(parsed.error().message.rfind(c.expect, 0), 0u)
        << "got: " << parsed.error().message << "\nwant: " << c.expect;
  }
}

TEST(SimHalButtons, BounceDoesNotCountAsTwoPresses) {
  hal::SimulatedClock clock;
  SimButtonsOptions options;
  options.script = script("100 press next\n400 release next\n600 press next\n650 release next\n");
  SimButtons buttons(clock, options);
  // The bounce really is there: more raw edges than scripted transitions.
  EXPECT_GT(buttons.rawTimeline().size(), 8u);
  ASSERT_TRUE(buttons.start().ok());
  const std::vector<std::string> events = followTo(clock, buttons, 1000 * kNsPerMs);
  EXPECT_EQ(events, (std::vector<std::string>{"next press @100", "next release @400",
                                              "next press @600", "next release @650"}));
  EXPECT_EQ(buttons.stats().raw_edges, buttons.rawTimeline().size());
}

TEST(SimHalButtons, EventsCarryTheScriptedTimeAndArriveAfterTheSettleTime) {
  hal::SimulatedClock clock(2 * hal::kNsPerSecond);
  const int64_t t0 = clock.nowNs();
  SimButtonsOptions options;
  options.script = script("100 press preset2\n");
  options.debounce = {20 * kNsPerMs, 1000 * kNsPerMs};
  options.bounce.window_ns = 3 * kNsPerMs;
  SimButtons buttons(clock, options);
  ASSERT_TRUE(buttons.start().ok());
  // Raw edges from 100 to < 103 ms; the press is certain 20 ms after the last.
  EXPECT_TRUE(followTo(clock, buttons, t0 + 120 * kNsPerMs - 1).empty());
  std::vector<std::string> events = followTo(clock, buttons, t0 + 123 * kNsPerMs);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0], "preset2 press @" + std::to_string((t0 + 100 * kNsPerMs) / kNsPerMs));
  // Held: a LongPress at exactly 100 ms + 1 s, and nothing else (a stuck button).
  EXPECT_TRUE(followTo(clock, buttons, t0 + 1100 * kNsPerMs - 1).empty());
  clock.advanceTo(t0 + 1100 * kNsPerMs);
  ASSERT_TRUE(hal::isReadable(buttons.eventFd()));  // the debounce timer
  const std::optional<hal::ButtonEvent> longPress = buttons.take();
  ASSERT_TRUE(longPress.has_value());
  EXPECT_EQ(longPress->action, ButtonAction::LongPress);
  EXPECT_EQ(longPress->timestamp_ns, t0 + 1100 * kNsPerMs);
  EXPECT_TRUE(followTo(clock, buttons, t0 + 10 * hal::kNsPerSecond).empty());
}

TEST(SimHalButtons, SeveralButtonsInterleaved) {
  hal::SimulatedClock clock;
  SimButtonsOptions options;
  options.buttons = {"preset1", "preset2", "preset3", "next", "mode"};
  options.script = script(
      "100 press mode\n"
      "150 press preset3\n"
      "200 release preset3\n"
      "1300 release mode\n");
  SimButtons buttons(clock, options);
  ASSERT_TRUE(buttons.start().ok());
  const std::vector<std::string> events = followTo(clock, buttons, 2000 * kNsPerMs);
  EXPECT_EQ(events, (std::vector<std::string>{"mode press @100", "preset3 press @150",
                                              "preset3 release @200", "mode long-press @1100",
                                              "mode release @1300"}));
}

TEST(SimHalButtons, AJumpingClockGivesTheSameEvents) {
  hal::SimulatedClock clock;
  SimButtonsOptions options;
  options.script = script("100 press next\n1500 release next\n");
  SimButtons buttons(clock, options);
  ASSERT_TRUE(buttons.start().ok());
  clock.advanceTo(5 * hal::kNsPerSecond);  // a consumer that looks only once
  EXPECT_EQ(drain(buttons), (std::vector<std::string>{"next press @100", "next long-press @1100",
                                                      "next release @1500"}));
}

TEST(SimHalButtons, SameSeedSameBounceOtherSeedOtherBounce) {
  hal::SimulatedClock clock;
  SimButtonsOptions options;
  options.script = script("100 press next\n400 release next\n");
  const SimButtons a(clock, options);
  const SimButtons b(clock, options);
  options.bounce.seed = 99;
  const SimButtons c(clock, options);
  const auto times = [](const SimButtons& s) {
    std::vector<int64_t> t;
    for (const hal::RawEdge& e : s.rawTimeline()) {
      t.push_back(e.timestamp_ns);
    }
    return t;
  };
  EXPECT_EQ(times(a), times(b));
  EXPECT_NE(times(a), times(c));
}

TEST(SimHalButtons, StopDiscardsAndRestartReplaysTheScript) {
  hal::SimulatedClock clock;
  SimButtonsOptions options;
  options.script = script("100 press next\n200 release next\n");
  SimButtons buttons(clock, options);
  ASSERT_TRUE(buttons.start().ok());
  clock.advanceTo(150 * kNsPerMs);
  buttons.stop();
  EXPECT_FALSE(buttons.take().has_value());
  EXPECT_EQ(clock.waiterCount(), 0);
  clock.advanceTo(1000 * kNsPerMs);
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(followTo(clock, buttons, 2000 * kNsPerMs),
            (std::vector<std::string>{"next press @1100", "next release @1200"}));
}

TEST(SimHalButtons, SettingsWithAnInlineScript) {
  registerSimBackends();
  hal::SimulatedClock clock;
  const toml::table root = parseToml(R"([buttons.sim]
buttons = ["preset1", "next"]
settle_ms = 10
long_press_ms = 500
seed = 7
script = """
100 press next
300 release next
"""
)",
                                     "unit.toml");
  const hal::BackendContext ctx{
      clock, root["buttons"]["sim"].as_table(), "unit.toml", "buttons.sim", {}};
  Result<std::unique_ptr<hal::ButtonInput>> made = hal::createButtons("sim", ctx);
  ASSERT_TRUE(made.ok()) << made.error().message;
  hal::ButtonInput& buttons = **made;
  EXPECT_EQ(buttons.debounceConfig().settle_ns, 10 * kNsPerMs);
  ASSERT_TRUE(buttons.start().ok());
  EXPECT_EQ(followTo(clock, buttons, 1000 * kNsPerMs),
            (std::vector<std::string>{"next press @100", "next release @300"}));
}

TEST(SimHalButtons, InlineScriptErrorsNameTheSettingsFileLine) {
  registerSimBackends();
  hal::SimulatedClock clock;
  const toml::table root = parseToml(R"([buttons.sim]
buttons = ["next"]
script = """
100 press next
200 release next
300 press mode
"""
)",
                                     "unit.toml");
  const hal::BackendContext ctx{
      clock, root["buttons"]["sim"].as_table(), "unit.toml", "buttons.sim", {}};
  Result<std::unique_ptr<hal::ButtonInput>> made = hal::createButtons("sim", ctx);
  ASSERT_FALSE(made.ok());
  EXPECT_EQ(made.error().message,
            "unit.toml:6: unknown button 'mode'; buttons.sim.buttons lists next");

  const toml::table bad = parseToml(
      "[buttons.sim]\nscript = \"\"\"\n100 press next\n100 hold next\n\"\"\"\n", "unit.toml");
  const hal::BackendContext bad_ctx{
      clock, bad["buttons"]["sim"].as_table(), "unit.toml", "buttons.sim", {}};
  Result<std::unique_ptr<hal::ButtonInput>> refused = hal::createButtons("sim", bad_ctx);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message.rfind("unit.toml:4: the action must be", 0), 0u)
      << refused.error().message;
}

}  // namespace
}  // namespace lenslet::sim

// What every ButtonInput backend must do (hal/include/hal/buttons.h), run
// over each one: the simulator's script (with its contact bounce), and GPIO
// over the fake line boundary. Both are given the same presses and must
// report the same events; what only one backend has (line requests, bias,
// LEDs, the script format) stays in that backend's own tests.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hal/buttons.h"
#include "hal/clock.h"
#include "hal/gpio/gpio_buttons.h"
#include "hal/unique_fd.h"
#include "sim/hal/sim_buttons.h"
#include "tests/support/fake_gpio_lines.h"

namespace lenslet::hal {
namespace {

const std::vector<std::string> kButtons = {"next", "mode"};

// A press or a release of kButtons[button], at_ms after start().
struct Edge {
  int64_t at_ms = 0;
  size_t button = 0;
  bool pressed = false;
};

// Buttons of one backend that go through `edges`, on a simulated clock.
class ButtonsRig {
 public:
  virtual ~ButtonsRig() = default;
  virtual ButtonInput& buttons() = 0;

  void start() {
    t0_ = clock_.nowNs();
    ASSERT_TRUE(buttons().start().ok());
  }
  // Moves the clock 1 ms at a time to `until_ms` after start(), the edges
  // happening on the way; with `take`, takes the events whenever the fd is
  // readable, as the event loop does. "next press @100" (ms after start()).
  std::vector<std::string> run(int64_t until_ms, bool take = true) {
    std::vector<std::string> out;
    while (clock_.nowNs() < t0_ + until_ms * kNsPerMs) {
      clock_.advanceBy(kNsPerMs);
      edgesUpTo(clock_.nowNs() - t0_);
      if (take && isReadable(buttons().eventFd())) {
        while (std::optional<ButtonEvent> e = buttons().take()) {
          out.push_back(e->button + " " + toString(e->action) + " @" +
                        std::to_string((e->timestamp_ns - t0_) / kNsPerMs));
        }
        EXPECT_FALSE(isReadable(buttons().eventFd()));
      }
    }
    return out;
  }

 protected:
  // The device side: the edges up to this long after start() happen.
  virtual void edgesUpTo(int64_t since_start_ns) = 0;

  SimulatedClock clock_{10 * kNsPerSecond};
  int64_t t0_ = 0;
};

class SimRig final : public ButtonsRig {
 public:
  explicit SimRig(const std::vector<Edge>& edges) {
    std::string text;
    for (const Edge& e : edges) {
      text += std::to_string(e.at_ms) + (e.pressed ? " press " : " release ") + kButtons[e.button] +
              "\n";
    }
    Result<std::vector<sim::ButtonScriptEvent>> script = sim::parseButtonScript(text, "edges");
    EXPECT_TRUE(script.ok()) << script.error().message;
    sim::SimButtonsOptions options;
    options.buttons = kButtons;
    options.script = script.ok() ? *script : std::vector<sim::ButtonScriptEvent>{};
    buttons_ = std::make_unique<sim::SimButtons>(clock_, options);
  }
  ButtonInput& buttons() override { return *buttons_; }

 private:
  void edgesUpTo(int64_t) override {}  // the script plays from start() on its own
  std::unique_ptr<sim::SimButtons> buttons_;
};

class GpioRig final : public ButtonsRig {
 public:
  explicit GpioRig(std::vector<Edge> edges) : edges_(std::move(edges)) {
    lines_->addChip("gpiochip0", 32);
    gpio::GpioButtonsOptions options;
    for (size_t i = 0; i < kButtons.size(); ++i) {
      // Active low with a pull-up, the default: pressing pulls the line low.
      options.buttons.push_back(
          {kButtons[i], gpio::LineAddress{"", "gpiochip0", static_cast<unsigned>(kLine + i)}, {}});
    }
    buttons_ = std::make_unique<gpio::GpioButtons>(clock_, lines_, options);
  }
  ButtonInput& buttons() override { return *buttons_; }

 private:
  static constexpr unsigned kLine = 17;
  static constexpr int64_t kDeviceAhead = 5 * kNsPerSecond + 123'456'789;
  void edgesUpTo(int64_t since_start_ns) override {
    for (; next_ < edges_.size() && edges_[next_].at_ms * kNsPerMs <= since_start_ns; ++next_) {
      const Edge& e = edges_[next_];
      lines_->drive("gpiochip0", static_cast<unsigned>(kLine + e.button), !e.pressed,
                    t0_ + e.at_ms * kNsPerMs + kDeviceAhead);
    }
  }
  std::vector<Edge> edges_;
  size_t next_ = 0;
  std::shared_ptr<testing::FakeGpioLines> lines_ =
      std::make_shared<testing::FakeGpioLines>(clock_, kDeviceAhead);
  std::unique_ptr<gpio::GpioButtons> buttons_;
};

struct ButtonsBackend {
  std::string name;
  std::function<std::unique_ptr<ButtonsRig>(const std::vector<Edge>&)> make;
};

class HalButtonsConformance : public ::testing::TestWithParam<ButtonsBackend> {
 protected:
  std::unique_ptr<ButtonsRig> rig(const std::vector<Edge>& edges) { return GetParam().make(edges); }
};

TEST_P(HalButtonsConformance, NamesTheButtonsItWasGiven) {
  std::unique_ptr<ButtonsRig> r = rig({});
  EXPECT_EQ(r->buttons().buttonNames(), kButtons);
}

TEST_P(HalButtonsConformance, APressAndAReleaseAreStampedWhenTheyHappened) {
  std::unique_ptr<ButtonsRig> r = rig({{100, 0, true}, {400, 0, false}});
  r->start();
  EXPECT_EQ(r->run(1000), (std::vector<std::string>{"next press @100", "next release @400"}));
  EXPECT_EQ(r->buttons().stats().events, 2u);
}

TEST_P(HalButtonsConformance, AHoldGivesOneLongPressThenTheRelease) {
  std::unique_ptr<ButtonsRig> r = rig({{100, 0, true}, {2500, 0, false}});
  r->start();
  EXPECT_EQ(r->run(3000), (std::vector<std::string>{"next press @100", "next long-press @1100",
                                                    "next release @2500"}));
}

TEST_P(HalButtonsConformance, TwoButtonsKeepTheOrderOfTheirEvents) {
  std::unique_ptr<ButtonsRig> r =
      rig({{100, 0, true}, {150, 1, true}, {300, 0, false}, {350, 1, false}});
  r->start();
  EXPECT_EQ(r->run(600), (std::vector<std::string>{"next press @100", "mode press @150",
                                                   "next release @300", "mode release @350"}));
}

TEST_P(HalButtonsConformance, StopDiscardsWhatWasNotTakenAndStartingTwiceIsAProgrammingError) {
  std::unique_ptr<ButtonsRig> r = rig({{100, 0, true}, {200, 0, false}});
  r->start();
  EXPECT_TRUE(r->buttons().running());
  EXPECT_THROW(static_cast<void>(r->buttons().start()), std::logic_error);
  EXPECT_TRUE(r->run(300, /*take=*/false).empty());
  r->buttons().stop();
  EXPECT_FALSE(r->buttons().running());
  EXPECT_FALSE(r->buttons().take().has_value());
  EXPECT_FALSE(isReadable(r->buttons().eventFd()));
}

std::string backendName(const ::testing::TestParamInfo<ButtonsBackend>& param) {
  return param.param.name;
}

INSTANTIATE_TEST_SUITE_P(EveryBackend, HalButtonsConformance,
                         ::testing::Values(ButtonsBackend{"Sim",
                                                          [](const std::vector<Edge>& edges) {
                                                            return std::unique_ptr<ButtonsRig>(
                                                                new SimRig(edges));
                                                          }},
                                           ButtonsBackend{"Gpio",
                                                          [](const std::vector<Edge>& edges) {
                                                            return std::unique_ptr<ButtonsRig>(
                                                                new GpioRig(edges));
                                                          }}),
                         backendName);

}  // namespace
}  // namespace lenslet::hal

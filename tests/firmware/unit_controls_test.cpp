// UnitControls, the buttons' state machine, with the default bindings
// (preset1..3 select on press; "next" steps forward on a short press and
// back on a long one; "mode" toggles polygon / point cloud on a short press
// and freezes on a long one): what changes on each event, wrap-around, and
// what a reload keeps.

#include "firmware/unit_controls.h"

#include <string>

#include <gtest/gtest.h>

#include "config/unit_config.h"
#include "hal/buttons.h"

namespace lenslet::firmware {
namespace {

hal::ButtonEvent press(const std::string& button) {
  return {button, hal::ButtonAction::Press, 0};
}
hal::ButtonEvent longPress(const std::string& button) {
  return {button, hal::ButtonAction::LongPress, 0};
}
hal::ButtonEvent release(const std::string& button) {
  return {button, hal::ButtonAction::Release, 0};
}

TEST(FirmwareUnitControls, StartsAtTheConfiguredPresetAndMethod) {
  UnitConfig config;
  config.start_preset = 2;
  config.method = ModelMethod::PolygonEdge;
  const UnitControls controls(config);
  EXPECT_EQ(controls.presetIndex(), 2);
  EXPECT_EQ(controls.preset().name, "far");
  EXPECT_EQ(controls.preset().depth_mm, 53.0);
  EXPECT_EQ(controls.method(), ModelMethod::PolygonEdge);
  EXPECT_FALSE(controls.frozen());
}

TEST(FirmwareUnitControls, APresetButtonWithoutALongActionFiresOnPress) {
  UnitControls controls{UnitConfig{}};  // starts at middle
  ControlChange c = controls.onButton(press("preset1"));
  EXPECT_TRUE(c.preset);
  EXPECT_FALSE(c.method || c.freeze);
  EXPECT_EQ(controls.preset().name, "near");
  EXPECT_FALSE(controls.onButton(release("preset1")).any());
  // The active preset again: nothing changes.
  EXPECT_FALSE(controls.onButton(press("preset1")).any());
  c = controls.onButton(press("preset3"));
  EXPECT_TRUE(c.preset);
  EXPECT_EQ(controls.presetIndex(), 2);
}

TEST(FirmwareUnitControls, AButtonWithALongActionFiresItsShortOneOnRelease) {
  UnitControls controls{UnitConfig{}};
  EXPECT_FALSE(controls.onButton(press("next")).any());
  EXPECT_EQ(controls.presetIndex(), 1);
  EXPECT_TRUE(controls.onButton(release("next")).preset);
  EXPECT_EQ(controls.preset().name, "far");
  // Forward from the last preset wraps to the first.
  controls.onButton(press("next"));
  controls.onButton(release("next"));
  EXPECT_EQ(controls.preset().name, "near");
}

TEST(FirmwareUnitControls, ALongPressFiresOnlyTheLongAction) {
  UnitControls controls{UnitConfig{}};
  EXPECT_FALSE(controls.onButton(press("next")).any());
  EXPECT_TRUE(controls.onButton(longPress("next")).preset);  // previous: middle -> near
  EXPECT_EQ(controls.preset().name, "near");
  EXPECT_FALSE(controls.onButton(release("next")).any());  // not also "next"
  EXPECT_EQ(controls.preset().name, "near");
  // Back from the first preset wraps to the last.
  controls.onButton(press("next"));
  controls.onButton(longPress("next"));
  controls.onButton(release("next"));
  EXPECT_EQ(controls.preset().name, "far");
  // The next short press is short again.
  controls.onButton(press("next"));
  EXPECT_TRUE(controls.onButton(release("next")).preset);
  EXPECT_EQ(controls.preset().name, "near");
}

TEST(FirmwareUnitControls, ModeTogglesTheMethodAndALongModeFreezes) {
  const ModelMethod configured = UnitConfig{}.method;
  ASSERT_NE(configured, ModelMethod::Points);
  UnitControls controls{UnitConfig{}};
  controls.onButton(press("mode"));
  ControlChange c = controls.onButton(release("mode"));
  EXPECT_TRUE(c.method);
  EXPECT_FALSE(c.preset || c.freeze);
  EXPECT_EQ(controls.method(), ModelMethod::Points);
  controls.onButton(press("mode"));
  controls.onButton(release("mode"));
  EXPECT_EQ(controls.method(), configured);  // back to the configured polygon method

  controls.onButton(press("mode"));
  c = controls.onButton(longPress("mode"));
  EXPECT_TRUE(c.freeze);
  EXPECT_FALSE(c.method || c.preset);
  EXPECT_TRUE(controls.frozen());
  EXPECT_FALSE(controls.onButton(release("mode")).any());
  EXPECT_EQ(controls.method(), configured);  // the long press did not toggle it
  controls.onButton(press("mode"));
  controls.onButton(longPress("mode"));
  EXPECT_FALSE(controls.frozen());
}

TEST(FirmwareUnitControls, ToggleGoesToPointsAndBackToTheConfiguredPolygonMethod) {
  UnitConfig config;
  config.method = ModelMethod::PolygonEdge;
  UnitControls controls(config);
  EXPECT_TRUE(controls.apply({UnitActionKind::ToggleMethod, 0}).method);
  EXPECT_EQ(controls.method(), ModelMethod::Points);
  controls.apply({UnitActionKind::ToggleMethod, 0});
  EXPECT_EQ(controls.method(), ModelMethod::PolygonEdge);
}

TEST(FirmwareUnitControls, UnboundButtonsAndOutOfRangePresetsChangeNothing) {
  UnitControls controls{UnitConfig{}};
  EXPECT_FALSE(controls.onButton(press("doorbell")).any());
  EXPECT_FALSE(controls.onButton(longPress("preset1")).any());  // no long action for it
  EXPECT_FALSE(controls.apply({UnitActionKind::SelectPreset, 3}).any());
  EXPECT_FALSE(controls.apply({UnitActionKind::SelectPreset, -1}).any());
  EXPECT_EQ(controls.presetIndex(), 1);
}

TEST(FirmwareUnitControls, AReloadKeepsThePresetByNameAndAToggledMethod) {
  UnitControls controls{UnitConfig{}};
  controls.onButton(press("preset3"));  // far
  controls.apply({UnitActionKind::ToggleMethod, 0});
  ASSERT_EQ(controls.method(), ModelMethod::Points);

  UnitConfig next;
  next.presets = {{"close", 30.0}, {"far", 55.0}};
  next.start_preset = 0;
  controls.reconfigure(next);
  EXPECT_EQ(controls.presetIndex(), 1);  // "far" is still there, now second
  EXPECT_EQ(controls.preset().depth_mm, 55.0);
  EXPECT_EQ(controls.method(), ModelMethod::Points);  // the file did not change the method

  UnitConfig other;
  other.presets = {{"a", 35.0}, {"b", 45.0}};
  other.start_preset = 1;
  other.method = ModelMethod::PolygonEdge;  // the file changed it: the file wins
  controls.reconfigure(other);
  EXPECT_EQ(controls.preset().name, "b");  // "far" is gone: the new start preset
  EXPECT_EQ(controls.method(), ModelMethod::PolygonEdge);
}

TEST(FirmwareUnitControls, AReloadTakesNewBindings) {
  UnitControls controls{UnitConfig{}};
  UnitConfig next;
  next.service.on_press = {{"preset1", {UnitActionKind::Freeze, 0}}};
  next.service.on_long_press.clear();
  controls.reconfigure(next);
  EXPECT_TRUE(controls.onButton(press("preset1")).freeze);
  EXPECT_TRUE(controls.frozen());
  EXPECT_FALSE(controls.onButton(press("preset3")).any());
  controls.onButton(press("next"));
  EXPECT_FALSE(controls.onButton(release("next")).any());
}

}  // namespace
}  // namespace lenslet::firmware

#pragma once
// What the buttons control: the active depth-plane preset, the model method
// and the freeze. Pure state, no devices: the service feeds it button
// events and reads what to render.
//
// Press or long press: a button with a long-press action fires its short
// action on release (when the hold stayed short), so that a long press never
// also fires the short action; a button without one fires on press, at once.

#include <optional>
#include <string>
#include <vector>

#include "config/unit_config.h"
#include "hal/buttons.h"

namespace lenslet::firmware {

struct ControlChange {
  bool preset = false;
  bool method = false;
  bool freeze = false;
  bool any() const { return preset || method || freeze; }
};

class UnitControls {
 public:
  explicit UnitControls(const UnitConfig& config);

  // Takes a new configuration (SIGHUP): keeps the active preset by name if
  // the new list still has it, else the new start preset.
  void reconfigure(const UnitConfig& config);

  // A debounced button event; returns what changed (nothing for a button
  // with no action, or an action that changes nothing).
  ControlChange onButton(const hal::ButtonEvent& event);
  ControlChange apply(const UnitAction& action);

  const DepthPreset& preset() const { return presets_[active_]; }
  int presetIndex() const { return active_; }
  ModelMethod method() const { return method_; }
  bool frozen() const { return frozen_; }

 private:
  const UnitAction* binding(const std::vector<ButtonBinding>& list,
                            const std::string& button) const;

  std::vector<DepthPreset> presets_;
  std::vector<ButtonBinding> on_press_;
  std::vector<ButtonBinding> on_long_press_;
  int active_ = 0;
  ModelMethod method_ = ModelMethod::Polygon;
  ModelMethod configured_method_ = ModelMethod::Polygon;
  bool frozen_ = false;
  std::vector<std::string> long_held_;  // buttons whose LongPress fired in this hold
};

const char* methodName(ModelMethod method);

}  // namespace lenslet::firmware

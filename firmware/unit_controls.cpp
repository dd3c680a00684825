#include "firmware/unit_controls.h"

#include <algorithm>

namespace lenslet::firmware {

const char* methodName(ModelMethod method) {
  switch (method) {
    case ModelMethod::Polygon:
      return "polygon";
    case ModelMethod::PolygonEdge:
      return "polygon-edge";
    case ModelMethod::PolygonOutline:
      return "polygon-outline";
    case ModelMethod::Points:
      return "point cloud";
  }
  return "?";
}

UnitControls::UnitControls(const UnitConfig& config)
    : presets_(config.presets),
      on_press_(config.service.on_press),
      on_long_press_(config.service.on_long_press),
      active_(config.start_preset),
      method_(config.method),
      configured_method_(config.method) {}

void UnitControls::reconfigure(const UnitConfig& config) {
  const std::string active_name = preset().name;
  presets_ = config.presets;
  on_press_ = config.service.on_press;
  on_long_press_ = config.service.on_long_press;
  active_ = config.start_preset;
  for (size_t i = 0; i < presets_.size(); ++i) {
    if (presets_[i].name == active_name) {
      active_ = static_cast<int>(i);
    }
  }
  // A method toggled by the buttons stays toggled unless the file changed it.
  if (config.method != configured_method_) {
    method_ = config.method;
    configured_method_ = config.method;
  }
}

const UnitAction* UnitControls::binding(const std::vector<ButtonBinding>& list,
                                        const std::string& button) const {
  for (const ButtonBinding& b : list) {
    if (b.button == button) {
      return &b.action;
    }
  }
  return nullptr;
}

ControlChange UnitControls::onButton(const hal::ButtonEvent& event) {
  const UnitAction* short_action = binding(on_press_, event.button);
  const UnitAction* long_action = binding(on_long_press_, event.button);
  const auto held_long = std::find(long_held_.begin(), long_held_.end(), event.button);
  switch (event.action) {
    case hal::ButtonAction::Press:
      if (held_long != long_held_.end()) {
        long_held_.erase(held_long);
      }
      if (short_action && !long_action) {
        return apply(*short_action);
      }
      return {};
    case hal::ButtonAction::LongPress:
      if (long_action) {
        long_held_.push_back(event.button);
        return apply(*long_action);
      }
      return {};
    case hal::ButtonAction::Release:
      if (held_long != long_held_.end()) {
        long_held_.erase(held_long);
        return {};
      }
      if (short_action && long_action) {
        return apply(*short_action);
      }
      return {};
  }
  return {};
}

ControlChange UnitControls::apply(const UnitAction& action) {
  ControlChange change;
  const int count = static_cast<int>(presets_.size());
  const int before = active_;
  switch (action.kind) {
    case UnitActionKind::SelectPreset:
      if (action.preset >= 0 && action.preset < count) {
        active_ = action.preset;
      }
      break;
    case UnitActionKind::NextPreset:
      active_ = (active_ + 1) % count;
      break;
    case UnitActionKind::PreviousPreset:
      active_ = (active_ + count - 1) % count;
      break;
    case UnitActionKind::ToggleMethod:
      // Back from the point cloud to the configured model (the paper's
      // polygon when the configuration itself asks for points).
      if (method_ != ModelMethod::Points) {
        method_ = ModelMethod::Points;
      } else {
        method_ =
            configured_method_ == ModelMethod::Points ? ModelMethod::Polygon : configured_method_;
      }
      change.method = true;
      break;
    case UnitActionKind::Freeze:
      frozen_ = !frozen_;
      change.freeze = true;
      break;
  }
  change.preset = active_ != before;
  return change;
}

}  // namespace lenslet::firmware

// parseGpioButtonsSettings(): the [buttons.gpiod] table (keys documented in
// gpio_buttons.h).

#include <map>
#include <optional>
#include <string>
#include <utility>

#include "hal/gpio/gpio_buttons.h"
#include "hal/settings_reader.h"

namespace lenslet::hal::gpio {
namespace {

constexpr int64_t kMaxOffset = 65535;
constexpr int64_t kMaxPreset = 100;

std::string inQuotes(const std::string& text) {
  std::string out("'");
  out.append(text).append("'");
  return out;
}

// line = "NAME", or chip = "..." with offset = N; nullopt after a failure.
std::optional<LineAddress> readAddress(SettingsReader& r) {
  LineAddress address;
  int64_t offset = 0;
  r.text("line", address.name);
  r.text("chip", address.chip);
  r.integer("offset", int64_t{0}, kMaxOffset, offset);
  if (r.failed()) {
    return std::nullopt;
  }
  if (r.has("line")) {
    if (address.name.empty()) {
      r.fail("line", "must name a line, not be empty");
    } else if (r.has("chip") || r.has("offset")) {
      r.fail(r.has("chip") ? "chip" : "offset",
             "give line = \"<name>\" or chip and offset, not both");
    }
  } else if (r.has("chip")) {
    if (address.chip.empty()) {
      r.fail("chip", "must name a chip, not be empty");
    } else if (!r.has("offset")) {
      r.fail("chip", "needs offset = <line number on the chip> beside it");
    }
  } else if (r.has("offset")) {
    r.fail("offset", "needs chip = \"<gpiochip name>\" beside it");
  } else {
    r.failTable("needs line = \"<line name>\", or chip = \"<gpiochip name>\" and offset = <n>");
  }
  if (r.failed()) {
    return std::nullopt;
  }
  address.offset = static_cast<unsigned>(offset);
  return address;
}

Bias biasNamed(const std::string& name) {
  if (name == "pull-down") {
    return Bias::PullDown;
  }
  if (name == "disable") {
    return Bias::Disable;
  }
  if (name == "as-is") {
    return Bias::AsIs;
  }
  return Bias::PullUp;
}

}  // namespace

Result<GpioButtonsOptions> parseGpioButtonsSettings(const BackendContext& ctx) {
  SettingsReader reader(ctx);
  GpioButtonsOptions options;
  int64_t settle_ms = options.debounce.settle_ns / kNsPerMs;
  int64_t long_press_ms = options.debounce.long_press_ns / kNsPerMs;
  reader.integer("settle_ms", int64_t{1}, int64_t{1000}, settle_ms);
  reader.integer("long_press_ms", int64_t{2}, int64_t{60'000}, long_press_ms);
  reader.text("consumer", options.consumer);
  if (!reader.failed() && long_press_ms <= settle_ms) {
    reader.fail("long_press_ms", "must be above settle_ms (" + std::to_string(settle_ms) + ")");
  }
  if (!reader.failed() && options.consumer.empty()) {
    reader.fail("consumer", "must not be empty");
  }

  std::map<std::string, std::string> button_at;  // button -> the table that named it
  std::map<std::string, std::string> line_at;    // address -> the table that named it
  const auto claimLine = [&line_at](SettingsReader& r, const LineAddress& address) {
    const std::string key = address.byName() ? "line" : "chip";
    const auto [it, fresh] = line_at.emplace(address.toString(), r.path());
    if (!fresh) {
      r.fail(key, "line " + inQuotes(address.toString()) + " is already used by " + it->second);
    }
  };

  reader.tables("line", [&](SettingsReader& r) {
    GpioButtonLine b;
    std::string bias = toString(b.input.bias);
    r.text("button", b.button);
    r.boolean("active_low", b.input.active_low);
    r.oneOf("bias", {"pull-up", "pull-down", "disable", "as-is"}, bias);
    const std::optional<LineAddress> address = readAddress(r);
    if (r.failed() || !address) {
      return;
    }
    if (!r.has("button")) {
      r.failTable("needs button = \"<name>\"");
      return;
    }
    if (b.button.empty()) {
      r.fail("button", "must not be empty");
      return;
    }
    if (const auto [it, fresh] = button_at.emplace(b.button, r.path()); !fresh) {
      r.fail("button", "button " + inQuotes(b.button) + " is already on " + it->second);
      return;
    }
    claimLine(r, *address);
    b.line = *address;
    b.input.bias = biasNamed(bias);
    options.buttons.push_back(std::move(b));
  });

  std::map<size_t, std::string> led_at;  // preset -> the table that named it
  reader.tables("led", [&](SettingsReader& r) {
    GpioLed led;
    int64_t preset = 0;
    r.integer("preset", int64_t{1}, kMaxPreset, preset);
    r.boolean("active_low", led.active_low);
    const std::optional<LineAddress> address = readAddress(r);
    if (r.failed() || !address) {
      return;
    }
    if (!r.has("preset")) {
      r.failTable("needs preset = <1-based preset number>");
      return;
    }
    led.preset = static_cast<size_t>(preset - 1);
    if (const auto [it, fresh] = led_at.emplace(led.preset, r.path()); !fresh) {
      r.fail("preset", "preset " + std::to_string(preset) + " already has an LED on " + it->second);
      return;
    }
    claimLine(r, *address);
    led.line = *address;
    options.leds.push_back(std::move(led));
  });

  if (!reader.failed() && options.buttons.empty()) {
    reader.failTable("needs at least one [[" + reader.dotted("line") +
                     "]] table (button = \"...\", line = \"...\")");
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  options.debounce = {settle_ms * kNsPerMs, long_press_ms * kNsPerMs};
  return options;
}

}  // namespace lenslet::hal::gpio

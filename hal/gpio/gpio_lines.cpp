#include "hal/gpio/gpio_lines.h"

namespace lenslet::hal::gpio {

const char* toString(Bias bias) {
  switch (bias) {
    case Bias::AsIs:
      return "as-is";
    case Bias::PullUp:
      return "pull-up";
    case Bias::PullDown:
      return "pull-down";
    case Bias::Disable:
      return "disable";
  }
  return "?";
}

std::string LineAddress::toString() const {
  if (byName()) {
    return name;
  }
  std::string out = chip;
  out.append(":").append(std::to_string(offset));
  return out;
}

std::string describeLine(std::string_view chip, unsigned offset, std::string_view name) {
  std::string out(chip);
  out.append(":").append(std::to_string(offset));
  if (!name.empty()) {
    out.append(" (").append(name).append(")");
  }
  return out;
}

}  // namespace lenslet::hal::gpio

#include "hal/v4l2/v4l2_device.h"

namespace lenslet::hal::v4l2 {

std::string fourccName(uint32_t code) {
  std::string name;
  for (int shift = 0; shift < 32; shift += 8) {
    name.push_back(static_cast<char>((code >> shift) & 0xffu));
  }
  while (!name.empty() && (name.back() == ' ' || name.back() == '\0')) {
    name.pop_back();
  }
  return name;
}

bool FrameSizeRange::contains(uint32_t width, uint32_t height) const {
  const auto fits = [](uint32_t v, uint32_t lo, uint32_t hi, uint32_t step) {
    return v >= lo && v <= hi && (v - lo) % (step == 0 ? 1 : step) == 0;
  };
  return fits(width, min_width, max_width, step_width) &&
         fits(height, min_height, max_height, step_height);
}

}  // namespace lenslet::hal::v4l2

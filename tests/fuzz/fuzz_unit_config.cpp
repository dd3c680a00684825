// The unit configuration (config/unit_config.h) from arbitrary text.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "config/unit_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const lenslet::Result<lenslet::UnitConfig> config = lenslet::parseUnitConfig(text, "fuzz.toml");
  (void)config.ok();
  return 0;
}

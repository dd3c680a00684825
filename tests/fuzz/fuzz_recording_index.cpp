// A recording's frame index (frames.csv, hal/replay/recording_reader.h) from
// arbitrary text.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hal/replay/recording_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)lenslet::hal::replay::parseRecordingIndex(text, "frames.csv").ok();
  return 0;
}

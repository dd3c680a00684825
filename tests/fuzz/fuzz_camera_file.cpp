// Camera files (pipeline/camera/camera_file.h) from arbitrary text. A file
// that parses must also survive formatCameraFile -> parseCameraFile.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "pipeline/camera/camera_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const lenslet::Result<lenslet::CameraModel> model = lenslet::parseCameraFile(text, "fuzz.toml");
  if (!model) {
    return 0;
  }
  const std::string again = lenslet::formatCameraFile(*model);
  const lenslet::Result<lenslet::CameraModel> back = lenslet::parseCameraFile(again, "again.toml");
  if (!back) {
    std::fprintf(stderr, "a parsed camera file does not read back: %s\n%s\n",
                 back.error().message.c_str(), again.c_str());
    std::abort();
  }
  return 0;
}

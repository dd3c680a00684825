#pragma once
// The on-disk layout of a recording, shared by its writer and its reader.
//
//   <folder>/camera.toml        the camera model, in the camera-file format
//                               (pipeline/camera/camera_file.h)
//   <folder>/frames.csv         one row per frame, in capture order:
//                                 index,sequence,timestamp_ns,depth,color
//                                 1,0,33333333,depth/000001.png,color/000001.png
//   <folder>/depth/000001.png   16-bit single-channel PNG, millimetres, 0 = no depth
//   <folder>/color/000001.png   8-bit BGR PNG (lossless), or
//   <folder>/color/000001.jpg   the JPEG exactly as the camera sent it
//
// index counts rows from 1 and names the files; sequence and timestamp_ns
// are the camera's (its Clock). The colour field is empty for a frame with
// no colour. Paths are relative to the folder, with '/'.

#include <cstddef>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace lenslet::hal::replay {

inline constexpr std::string_view kCameraFileName = "camera.toml";
inline constexpr std::string_view kFramesFileName = "frames.csv";
inline constexpr std::string_view kFramesHeader = "index,sequence,timestamp_ns,depth,color";
inline constexpr std::string_view kDepthFolder = "depth";
inline constexpr std::string_view kColorFolder = "color";

// "depth/000042.png" for index 42 (six digits, more when needed).
inline std::string frameFileName(std::string_view folder, size_t index, std::string_view ext) {
  return fmt::format("{}/{:06d}.{}", folder, index, ext);
}

}  // namespace lenslet::hal::replay

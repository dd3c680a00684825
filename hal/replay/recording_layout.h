#pragma once
// The on-disk layout of a recording, shared by its writer and its reader.
//
//   <folder>/camera.toml        the camera model, in the camera-file format
//                               (pipeline/camera/camera_file.h)
//   <folder>/frames.csv         one row per frame, in capture order:
//     index,sequence,timestamp_ns,depth,color,color_as_sent
//     1,0,33333333,depth/000001.png,color/000001.png,
//     2,1,66666667,depth/000002.png,color/000002.png,color_as_sent/000002.jpg
//   <folder>/depth/000001.png   16-bit single-channel PNG, millimetres, 0 = no depth
//   <folder>/color/000001.png   8-bit BGR PNG (lossless), or
//   <folder>/color/000001.jpg   the JPEG exactly as the camera sent it
//   <folder>/color_as_sent/000002.jpg
//                               RgbdFrame::color_as_sent, unchanged: the
//                               camera's own JPEG that `color` was derived from
//
// index counts rows from 1 and names the files; sequence and timestamp_ns
// are the camera's (its Clock). The colour field is empty for a frame with
// no colour, the color_as_sent field for a frame without
// RgbdFrame::color_as_sent. Recordings made before that column existed have
// the five-column header and are read as frames without it. Paths are
// relative to the folder, with '/'.

#include <cstddef>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace lenslet::hal::replay {

inline constexpr std::string_view kCameraFileName = "camera.toml";
inline constexpr std::string_view kFramesFileName = "frames.csv";
inline constexpr std::string_view kFramesHeader =
    "index,sequence,timestamp_ns,depth,color,color_as_sent";
// The header of recordings made before the color_as_sent column.
inline constexpr std::string_view kFramesHeaderWithoutColorAsSent =
    "index,sequence,timestamp_ns,depth,color";
inline constexpr std::string_view kDepthFolder = "depth";
inline constexpr std::string_view kColorFolder = "color";
inline constexpr std::string_view kColorAsSentFolder = "color_as_sent";

// "depth/000042.png" for index 42 (six digits, more when needed).
inline std::string frameFileName(std::string_view folder, size_t index, std::string_view ext) {
  return fmt::format("{}/{:06d}.{}", folder, index, ext);
}

}  // namespace lenslet::hal::replay

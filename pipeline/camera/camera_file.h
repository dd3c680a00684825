#pragma once
// Camera files (config/cameras/*.toml): the hand-written description of an
// RGB-D sensor's depth and colour cameras and the rigid motion between them.
// The loader is strict: unknown tables or keys, wrong types, missing keys and
// impossible values are refused with the file, line and key.
//
//   description = "..."              # optional
//   [depth]                          # required
//   width = 512                      # integer > 0
//   height = 424                     # integer > 0
//   fx = 364.42                      # number > 0 (integers accepted)
//   fy = 364.42                      # number > 0
//   cx = 263.35                      # number
//   cy = 199.57                      # number
//   distortion = [k1, k2, p1, p2, k3]  # optional, 5 numbers (or 4: k3 = 0)
//   [color]                          # required, same keys as [depth]
//   [depth_to_color]                 # optional; identity if absent
//   rotation = [9 numbers]           # row-major, orthonormal, det +1 (default identity)
//   translation_mm = [x, y, z]       # default 0
//
// Xc = rotation * Xd + translation_mm maps a depth-camera point to the colour
// camera, as in OpenCV's stereoCalibrate (R, T).

#include <filesystem>
#include <string>
#include <string_view>

#include "pipeline/camera/camera_model.h"
#include "pipeline/core/result.h"

namespace lenslet {

// source_name is used in messages (normally the path).
Result<CameraModel> parseCameraFile(std::string_view text, const std::string& source_name);
Result<CameraModel> loadCameraFile(const std::filesystem::path& path);

// The camera file text of `model`, which parseCameraFile reads back to an
// equal model: numbers are written in the shortest form that round-trips.
// An empty description is left out.
std::string formatCameraFile(const CameraModel& model, const std::string& description = {});

// Writes formatCameraFile(model, description) to `path` (replacing it). The
// folder must exist. Errors name the path.
Status writeCameraFile(const std::filesystem::path& path, const CameraModel& model,
                       const std::string& description = {});

}  // namespace lenslet

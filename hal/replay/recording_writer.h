#pragma once
// Writes RGB-D frames as a recording folder (layout in recording_layout.h)
// that RecordingReader and the "replay" camera play back.
//
// Depth is stored as 16-bit PNG in whole millimetres: each value is rounded
// to the nearest millimetre (halves away from zero), values at or above
// 65535 mm are stored as 65535, and 0, negative or NaN depth as 0 (no depth).
// Colour is stored losslessly as PNG, unless the caller passes the JPEG bytes
// the camera sent, which are written unchanged. A frame's color_as_sent (the
// camera's JPEG that its colour was derived from) is kept too, unchanged, as
// color_as_sent/NNNNNN.jpg.
//
// Every frame is complete on disk before its row is added to frames.csv
// (flushed per row), so a recording that is interrupted keeps every frame
// appended so far.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>

#include "pipeline/camera/camera_model.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::replay {

// Runs on: one thread at a time (not thread-safe).
class RecordingWriter {
 public:
  // Creates `folder` (and its parents) if needed, with depth/, color/ and the
  // frames.csv header. An existing folder must be empty. Errors name the
  // folder or file.
  static Result<RecordingWriter> create(const std::filesystem::path& folder);

  RecordingWriter(RecordingWriter&&) = default;
  RecordingWriter& operator=(RecordingWriter&&) = default;

  // Appends a frame. The first frame's camera model becomes camera.toml; a
  // later frame with another model is refused. depth_mm must be CV_32FC1 and
  // colour CV_8UC3 or empty. color_jpeg, when not empty, must be a JPEG
  // (starts with FF D8); it is written as color/NNNNNN.jpg and frame.color is
  // not used. frame.color_as_sent, when set, must be a JPEG too; it is
  // written as color_as_sent/NNNNNN.jpg. Errors name the file.
  Status append(const RgbdFrame& frame, std::span<const uint8_t> color_jpeg = {});

  size_t frameCount() const { return count_; }
  // Frames appended with their color_as_sent kept.
  size_t colorAsSentCount() const { return color_as_sent_count_; }
  const std::filesystem::path& folder() const { return folder_; }

 private:
  RecordingWriter(std::filesystem::path folder, std::ofstream frames);

  std::filesystem::path folder_;
  std::ofstream frames_;
  std::optional<CameraModel> camera_;
  size_t count_ = 0;
  size_t color_as_sent_count_ = 0;
};

}  // namespace lenslet::hal::replay

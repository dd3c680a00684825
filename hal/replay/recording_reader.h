#pragma once
// Reads a recording folder written by RecordingWriter (layout in
// recording_layout.h). open() reads camera.toml and frames.csv strictly;
// image files are read only by load(), so that a player finds a missing or
// corrupt file when it reaches that frame.
//
// Errors name the file and, for frames.csv, the line, e.g.
//   "rec/frames.csv:4: timestamp_ns 'x1' is not an integer"
//   "rec/frames.csv:7: depth image 'rec/depth/000006.png' does not exist"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/camera/camera_model.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::replay {

struct RecordingEntry {
  uint64_t sequence = 0;
  int64_t timestamp_ns = 0;
  std::string depth_file;  // relative to the folder
  std::string color_file;  // relative to the folder; empty: no colour
  // Relative to the folder; empty: no RgbdFrame::color_as_sent (always so in
  // recordings made before that column).
  std::string color_as_sent_file;
  int line = 0;  // in frames.csv, for messages
};

// The rows of a recording's frames.csv, checked as RecordingReader::open
// checks them (header, fields, indices in order, timestamps not going back,
// file names inside their folders); source_name names the file in messages.
Result<std::vector<RecordingEntry>> parseRecordingIndex(std::string_view text,
                                                        const std::string& source_name);

// Runs on: any thread; load() may run concurrently with itself (const).
class RecordingReader {
 public:
  // Errors if the folder, camera.toml or frames.csv is missing or malformed,
  // if frames.csv has no frame, or if timestamps go backwards.
  static Result<RecordingReader> open(const std::filesystem::path& folder);

  const std::filesystem::path& folder() const { return folder_; }
  const CameraModel& camera() const { return camera_; }
  const std::vector<RecordingEntry>& entries() const { return entries_; }
  size_t size() const { return entries_.size(); }

  // Frame i (0-based): depth in millimetres (whole numbers, as stored),
  // colour decoded to BGR (empty if the frame has none), color_as_sent with
  // the bytes of its file (null if none), the recorded sequence and
  // timestamp, and camera(). Checks the image sizes against
  // camera.toml. Throws std::out_of_range for i >= size().
  Result<RgbdFrame> load(size_t i) const;

  // The absolute path of a file named in frames.csv.
  std::filesystem::path pathOf(const std::string& file) const { return folder_ / file; }

 private:
  RecordingReader() = default;

  std::filesystem::path folder_;
  CameraModel camera_;
  std::vector<RecordingEntry> entries_;
};

}  // namespace lenslet::hal::replay

#include "hal/replay/recording_writer.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "hal/replay/recording_layout.h"
#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"

namespace lenslet::hal::replay {
namespace {

namespace fs = std::filesystem;

cv::Mat depthToMillimetres(const cv::Mat& depth_mm) {
  cv::Mat out(depth_mm.size(), CV_16UC1);
  for (int y = 0; y < depth_mm.rows; ++y) {
    const float* in = depth_mm.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < depth_mm.cols; ++x) {
      const float v = in[x];
      if (!(v > 0.0f)) {  // also NaN
        o[x] = 0;
      } else if (v >= 65535.0f) {
        o[x] = 65535;
      } else {
        o[x] = static_cast<uint16_t>(std::lround(v));
      }
    }
  }
  return out;
}

bool startsLikeJpeg(std::span<const uint8_t> bytes) {
  return bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8;
}

Status writeBytes(const fs::path& path, std::span<const uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return Error::io(fmt::format("cannot create '{}': {}", path.string(), std::strerror(errno)));
  }
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    return Error::io(fmt::format("cannot write '{}'", path.string()));
  }
  return Ok{};
}

}  // namespace

RecordingWriter::RecordingWriter(fs::path folder, std::ofstream frames)
    : folder_(std::move(folder)), frames_(std::move(frames)) {}

Result<RecordingWriter> RecordingWriter::create(const fs::path& folder) {
  std::error_code ec;
  if (fs::exists(folder, ec)) {
    if (!fs::is_directory(folder, ec)) {
      return Error::io(
          fmt::format("recording folder '{}' exists and is not a folder", folder.string()));
    }
    if (!fs::is_empty(folder, ec)) {
      return Error::io(fmt::format(
          "recording folder '{}' is not empty; choose a new folder (nothing is overwritten)",
          folder.string()));
    }
  }
  for (const fs::path& dir : {folder, folder / kDepthFolder, folder / kColorFolder}) {
    fs::create_directories(dir, ec);
    if (ec) {
      return Error::io(fmt::format("cannot create folder '{}': {}", dir.string(), ec.message()));
    }
  }
  const fs::path frames_path = folder / kFramesFileName;
  std::ofstream frames(frames_path, std::ios::binary | std::ios::trunc);
  if (!frames) {
    return Error::io(
        fmt::format("cannot create '{}': {}", frames_path.string(), std::strerror(errno)));
  }
  frames << kFramesHeader << '\n' << std::flush;
  if (!frames) {
    return Error::io(fmt::format("cannot write '{}'", frames_path.string()));
  }
  return RecordingWriter(folder, std::move(frames));
}

Status RecordingWriter::append(const RgbdFrame& frame, std::span<const uint8_t> color_jpeg) {
  const size_t index = count_ + 1;
  if (frame.depth_mm.type() != CV_32FC1 || frame.depth_mm.empty()) {
    return Error::io(
        fmt::format("recording '{}': frame {} (sequence {}): depth is not a CV_32FC1 image",
                    folder_.string(), index, frame.sequence));
  }
  if (color_jpeg.empty() && !frame.color.empty() && frame.color.type() != CV_8UC3) {
    return Error::io(fmt::format("recording '{}': frame {} (sequence {}): colour is not CV_8UC3",
                                 folder_.string(), index, frame.sequence));
  }
  if (!color_jpeg.empty() && !startsLikeJpeg(color_jpeg)) {
    return Error::io(
        fmt::format("recording '{}': frame {} (sequence {}): the colour bytes are not a "
                    "JPEG (no FF D8 start marker)",
                    folder_.string(), index, frame.sequence));
  }
  if (frame.color_as_sent && !startsLikeJpeg(*frame.color_as_sent)) {
    return Error::io(
        fmt::format("recording '{}': frame {} (sequence {}): color_as_sent is not a JPEG "
                    "(no FF D8 start marker)",
                    folder_.string(), index, frame.sequence));
  }
  if (!camera_) {
    if (Status s = writeCameraFile(folder_ / kCameraFileName, frame.camera,
                                   "the camera of this recording");
        !s) {
      return s;
    }
    camera_ = frame.camera;
  } else if (formatCameraFile(*camera_) != formatCameraFile(frame.camera)) {
    return Error::io(
        fmt::format("recording '{}': frame {} (sequence {}) has another camera model than {}; one "
                    "recording holds one camera",
                    folder_.string(), index, frame.sequence, kCameraFileName));
  }

  const std::string depth_name = frameFileName(kDepthFolder, index, "png");
  if (Status s = writeImage(folder_ / depth_name, depthToMillimetres(frame.depth_mm)); !s) {
    return s;
  }
  std::string color_name;
  if (!color_jpeg.empty()) {
    color_name = frameFileName(kColorFolder, index, "jpg");
    if (Status s = writeBytes(folder_ / color_name, color_jpeg); !s) {
      return s;
    }
  } else if (!frame.color.empty()) {
    color_name = frameFileName(kColorFolder, index, "png");
    if (Status s = writeImage(folder_ / color_name, frame.color); !s) {
      return s;
    }
  }
  std::string color_as_sent_name;
  if (frame.color_as_sent) {
    // Made with the first frame that needs it, so recordings of cameras
    // without it have no empty folder.
    std::error_code ec;
    const fs::path dir = folder_ / kColorAsSentFolder;
    fs::create_directories(dir, ec);
    if (ec) {
      return Error::io(fmt::format("cannot create folder '{}': {}", dir.string(), ec.message()));
    }
    color_as_sent_name = frameFileName(kColorAsSentFolder, index, "jpg");
    if (Status s = writeBytes(folder_ / color_as_sent_name, *frame.color_as_sent); !s) {
      return s;
    }
  }
  frames_ << fmt::format("{},{},{},{},{},{}\n", index, frame.sequence, frame.timestamp_ns,
                         depth_name, color_name, color_as_sent_name)
          << std::flush;
  if (!frames_) {
    return Error::io(fmt::format("cannot write '{}'", (folder_ / kFramesFileName).string()));
  }
  count_ = index;
  color_as_sent_count_ += frame.color_as_sent ? 1 : 0;
  return Ok{};
}

}  // namespace lenslet::hal::replay

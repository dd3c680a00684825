#include "hal/replay/recording_reader.h"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "hal/replay/recording_layout.h"
#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/core/text_file.h"

namespace lenslet::hal::replay {
namespace {

namespace fs = std::filesystem;

constexpr double kMillimetresPerMetre = 1000.0;

std::vector<std::string_view> splitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t begin = 0;
  for (;;) {
    const size_t comma = line.find(',', begin);
    fields.push_back(line.substr(begin, comma == std::string_view::npos ? comma : comma - begin));
    if (comma == std::string_view::npos) {
      return fields;
    }
    begin = comma + 1;
  }
}

template <typename T>
bool parseInteger(std::string_view text, T& out) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return !text.empty() && ec == std::errc() && ptr == end;
}

// A file inside the folder: relative, no "..", under the given subfolder.
bool isInside(std::string_view file, std::string_view subfolder) {
  const fs::path path(file);
  if (path.is_absolute() || file.substr(0, subfolder.size() + 1) != std::string(subfolder) + "/") {
    return false;
  }
  for (const fs::path& part : path) {
    if (part == "..") {
      return false;
    }
  }
  return true;
}

// The whole file, unchanged (color_as_sent is kept as the camera sent it).
Result<std::vector<uint8_t>> readBytes(const fs::path& path) {
  Result<std::string> text = readTextFile(path, "color_as_sent file");
  if (!text) {
    return text.error();
  }
  return std::vector<uint8_t>(text->begin(), text->end());
}

}  // namespace

Result<RecordingReader> RecordingReader::open(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    return Error::configuration(
        fmt::format("recording folder '{}' does not exist or is not a folder", folder.string()));
  }
  RecordingReader reader;
  reader.folder_ = folder;
  Result<CameraModel> camera = loadCameraFile(folder / kCameraFileName);
  if (!camera) {
    return Error::configuration(
        fmt::format("recording '{}': {}", folder.string(), camera.error().message));
  }
  reader.camera_ = *camera;

  const std::string csv = (folder / kFramesFileName).string();
  std::ifstream in(folder / kFramesFileName, std::ios::binary);
  if (!in) {
    return Error::configuration(
        fmt::format("{}: cannot open (a recording needs its frame list)", csv));
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    return Error::configuration(fmt::format("{}: read error", csv));
  }
  Result<std::vector<RecordingEntry>> entries = parseRecordingIndex(text, csv);
  if (!entries) {
    return entries.error();
  }
  reader.entries_ = std::move(entries).value();
  return reader;
}

Result<std::vector<RecordingEntry>> parseRecordingIndex(std::string_view text,
                                                        const std::string& csv) {
  std::vector<RecordingEntry> entries;
  int number = 0;
  size_t fields = 0;   // of the header, for every row
  std::string header;  // for messages
  const auto fail = [&](const std::string& what) {
    return Error::configuration(fmt::format("{}:{}: {}", csv, number, what));
  };
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) {
      end = text.size();
    }
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++number;
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
    }
    if (number == 1) {
      if (line == kFramesHeader) {
        fields = 6;
      } else if (line == kFramesHeaderWithoutColorAsSent) {
        fields = 5;
      } else {
        return fail(fmt::format("header is '{}', expected '{}' (or, in older recordings, '{}')",
                                line, kFramesHeader, kFramesHeaderWithoutColorAsSent));
      }
      header = line;
      continue;
    }
    if (line.empty()) {
      continue;  // a trailing blank line
    }
    const std::vector<std::string_view> f = splitFields(line);
    if (f.size() != fields) {
      return fail(fmt::format("{} field(s), expected {} ({})", f.size(), fields, header));
    }
    RecordingEntry entry;
    entry.line = number;
    size_t index = 0;
    if (!parseInteger(f[0], index) || index != entries.size() + 1) {
      return fail(fmt::format("index '{}' should be {} (rows count from 1, in order)", f[0],
                              entries.size() + 1));
    }
    if (!parseInteger(f[1], entry.sequence)) {
      return fail(fmt::format("sequence '{}' is not an unsigned integer", f[1]));
    }
    if (!parseInteger(f[2], entry.timestamp_ns)) {
      return fail(fmt::format("timestamp_ns '{}' is not an integer", f[2]));
    }
    if (!entries.empty() && entry.timestamp_ns < entries.back().timestamp_ns) {
      return fail(fmt::format("timestamp_ns {} is before the previous row's {}", entry.timestamp_ns,
                              entries.back().timestamp_ns));
    }
    if (!isInside(f[3], kDepthFolder)) {
      return fail(fmt::format("depth '{}' is not a file under {}/", f[3], kDepthFolder));
    }
    if (!f[4].empty() && !isInside(f[4], kColorFolder)) {
      return fail(fmt::format("color '{}' is not a file under {}/", f[4], kColorFolder));
    }
    if (fields == 6 && !f[5].empty() && !isInside(f[5], kColorAsSentFolder)) {
      return fail(
          fmt::format("color_as_sent '{}' is not a file under {}/", f[5], kColorAsSentFolder));
    }
    entry.depth_file = f[3];
    entry.color_file = f[4];
    if (fields == 6) {
      entry.color_as_sent_file = f[5];
    }
    entries.push_back(std::move(entry));
  }
  if (number == 0) {
    return Error::configuration(
        fmt::format("{}: empty, expected the header '{}'", csv, kFramesHeader));
  }
  if (entries.empty()) {
    return Error::configuration(fmt::format("{}: no frames (only the header)", csv));
  }
  return entries;
}

Result<RgbdFrame> RecordingReader::load(size_t i) const {
  const RecordingEntry& entry = entries_.at(i);
  const auto where = [&](const Error& error) {
    return Error::configuration(
        fmt::format("{}:{}: {}", (folder_ / kFramesFileName).string(), entry.line, error.message));
  };
  RgbdFrame frame;
  Result<cv::Mat> depth =
      loadDepthImage(pathOf(entry.depth_file), kMillimetresPerMetre, camera_.depth);
  if (!depth) {
    return where(depth.error());
  }
  frame.depth_mm = std::move(depth).value();
  if (!entry.color_file.empty()) {
    Result<cv::Mat> color = loadColorImage(pathOf(entry.color_file), camera_.color);
    if (!color) {
      return where(color.error());
    }
    frame.color = std::move(color).value();
  }
  if (!entry.color_as_sent_file.empty()) {
    Result<std::vector<uint8_t>> bytes = readBytes(pathOf(entry.color_as_sent_file));
    if (!bytes) {
      return where(bytes.error());
    }
    frame.color_as_sent = std::make_shared<const std::vector<uint8_t>>(std::move(bytes).value());
  }
  frame.camera = camera_;
  frame.sequence = entry.sequence;
  frame.timestamp_ns = entry.timestamp_ns;
  return frame;
}

}  // namespace lenslet::hal::replay

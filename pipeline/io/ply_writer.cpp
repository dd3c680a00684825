#include "pipeline/io/ply_writer.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "pipeline/core/text_file.h"

namespace lenslet {

namespace {

constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();
constexpr size_t kVertexBytes = 3 * sizeof(float) + 3;
constexpr size_t kFaceBytes = 1 + 3 * sizeof(int32_t);

// PLY counts and int indices are signed 32-bit.
constexpr size_t kMaxCount = static_cast<size_t>(std::numeric_limits<int32_t>::max());

template <typename T>
void appendLittleEndian(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    std::reverse(std::begin(bytes), std::end(bytes));
  }
  out.append(bytes, sizeof(T));
}

template <typename T>
T readLittleEndian(const char* data) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, data, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    std::reverse(std::begin(bytes), std::end(bytes));
  }
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

std::string header(size_t vertices, size_t faces) {
  return fmt::format(
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment written by lenslet\n"
      "element vertex {}\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property uchar red\n"
      "property uchar green\n"
      "property uchar blue\n"
      "element face {}\n"
      "property list uchar int vertex_indices\n"
      "end_header\n",
      vertices, faces);
}

}  // namespace

Status writePlyMesh(const std::filesystem::path& path, std::span<const float> xyz,
                    std::span<const uint8_t> rgb, std::span<const uint32_t> triangles) {
  if (xyz.size() % 3 != 0 || rgb.size() != xyz.size() || triangles.size() % 3 != 0) {
    throw std::invalid_argument(
        fmt::format("writePlyMesh: xyz has {} floats, rgb {} bytes, triangles {} indices; "
                    "expected multiples of 3 with rgb.size() == xyz.size()",
                    xyz.size(), rgb.size(), triangles.size()));
  }
  const size_t vertex_count = xyz.size() / 3;
  const size_t face_count = triangles.size() / 3;
  if (face_count > kMaxCount) {
    throw std::invalid_argument(
        fmt::format("writePlyMesh: {} faces exceed PLY's int range", face_count));
  }

  // Compact re-indexing in original vertex order keeps the file's vertex order
  // the same as the depth image's pixel order.
  std::vector<uint32_t> new_index(vertex_count, kUnused);
  for (uint32_t index : triangles) {
    if (index >= vertex_count) {
      throw std::invalid_argument(fmt::format(
          "writePlyMesh: triangle index {} out of range for {} vertices", index, vertex_count));
    }
    new_index[index] = 0;
  }
  size_t used = 0;
  for (uint32_t& slot : new_index) {
    if (slot != kUnused) {
      slot = static_cast<uint32_t>(used++);
    }
  }

  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    return Error::io(fmt::format("cannot write PLY mesh '{}': folder '{}' does not exist",
                                 path.string(), folder.string()));
  }

  std::string data = header(used, face_count);
  data.reserve(data.size() + used * kVertexBytes + face_count * kFaceBytes);
  for (size_t v = 0; v < vertex_count; ++v) {
    if (new_index[v] == kUnused) {
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      appendLittleEndian(data, xyz[3 * v + c]);
    }
    for (int c = 0; c < 3; ++c) {
      data.push_back(static_cast<char>(rgb[3 * v + c]));
    }
  }
  for (size_t f = 0; f < face_count; ++f) {
    data.push_back(3);
    for (int c = 0; c < 3; ++c) {
      appendLittleEndian(data, static_cast<int32_t>(new_index[triangles[3 * f + c]]));
    }
  }

  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return Error::io(fmt::format("cannot open PLY mesh '{}' for writing: {}", path.string(),
                                 std::strerror(errno)));
  }
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  out.close();
  if (!out) {
    return Error::io(
        fmt::format("writing PLY mesh '{}' failed: {}", path.string(), std::strerror(errno)));
  }
  return Ok{};
}

Result<PlyMesh> readPlyMesh(const std::filesystem::path& path) {
  // A file Lenslet wrote itself: a failure to read it is I/O, not configuration.
  Result<std::string> contents = readTextFile(path, "PLY mesh", ErrorKind::Io);
  if (!contents) {
    return contents.error();
  }
  return parsePlyMesh(*contents, path.string());
}

Result<PlyMesh> parsePlyMesh(std::string_view data, const std::string& source_name) {
  constexpr std::string_view kEnd = "end_header\n";
  const size_t end = data.find(kEnd);
  if (end == std::string::npos) {
    return Error::io(fmt::format("PLY mesh '{}' has no 'end_header' line", source_name));
  }
  const size_t body = end + kEnd.size();

  // The header must be what writePlyMesh writes for the counts it declares;
  // comment lines are skipped.
  std::vector<std::string> lines;
  {
    std::istringstream text(std::string(data.substr(0, body)));
    for (std::string line; std::getline(text, line);) {
      if (!line.empty() && line.back() == '\r') {
        line.pop_back();
      }
      if (line.rfind("comment", 0) != 0 && line.rfind("obj_info", 0) != 0) {
        lines.push_back(line);
      }
    }
  }
  auto count = [&lines](size_t at, std::string_view prefix) -> long long {
    if (at >= lines.size() || lines[at].rfind(prefix, 0) != 0) {
      return -1;
    }
    const std::string& line = lines[at];
    long long value = -1;
    const auto [end_ptr, ec] =
        std::from_chars(line.data() + prefix.size(), line.data() + line.size(), value);
    return ec == std::errc{} && end_ptr == line.data() + line.size() ? value : -1;
  };
  const long long vertices = count(2, "element vertex ");
  const long long faces = count(9, "element face ");
  if (vertices < 0 || faces < 0 || static_cast<size_t>(vertices) > kMaxCount ||
      static_cast<size_t>(faces) > kMaxCount) {
    return Error::io(
        fmt::format("PLY mesh '{}': header lacks valid 'element vertex N' / 'element face M' lines",
                    source_name));
  }
  std::vector<std::string> expected;
  {
    std::istringstream text(header(static_cast<size_t>(vertices), static_cast<size_t>(faces)));
    for (std::string line; std::getline(text, line);) {
      if (line.rfind("comment", 0) != 0) {
        expected.push_back(line);
      }
    }
  }
  if (lines != expected) {
    return Error::io(fmt::format(
        "PLY mesh '{}': header is not the binary_little_endian x y z / red green blue / "
        "vertex_indices layout that writePlyMesh writes",
        source_name));
  }

  const size_t n = static_cast<size_t>(vertices), m = static_cast<size_t>(faces);
  const size_t expected_bytes = n * kVertexBytes + m * kFaceBytes;
  if (data.size() - body != expected_bytes) {
    return Error::io(
        fmt::format("PLY mesh '{}': body has {} bytes, expected {} for {} vertices and "
                    "{} faces",
                    source_name, data.size() - body, expected_bytes, n, m));
  }

  PlyMesh mesh;
  mesh.xyz.reserve(3 * n);
  mesh.rgb.reserve(3 * n);
  mesh.triangles.reserve(3 * m);
  const char* p = data.data() + body;
  for (size_t v = 0; v < n; ++v) {
    for (int c = 0; c < 3; ++c, p += sizeof(float)) {
      mesh.xyz.push_back(readLittleEndian<float>(p));
    }
    for (int c = 0; c < 3; ++c, ++p) {
      mesh.rgb.push_back(static_cast<uint8_t>(*p));
    }
  }
  for (size_t f = 0; f < m; ++f) {
    if (static_cast<uint8_t>(*p) != 3) {
      return Error::io(fmt::format("PLY mesh '{}': face {} has {} vertices, expected 3",
                                   source_name, f, static_cast<int>(static_cast<uint8_t>(*p))));
    }
    ++p;
    for (int c = 0; c < 3; ++c, p += sizeof(int32_t)) {
      const int32_t index = readLittleEndian<int32_t>(p);
      if (index < 0 || static_cast<size_t>(index) >= n) {
        return Error::io(
            fmt::format("PLY mesh '{}': face {} has vertex index {}, but there are {} "
                        "vertices",
                        source_name, f, index, n));
      }
      mesh.triangles.push_back(static_cast<uint32_t>(index));
    }
  }
  return mesh;
}

}  // namespace lenslet

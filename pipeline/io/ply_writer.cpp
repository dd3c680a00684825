#include "pipeline/io/ply_writer.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>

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

}  // namespace lenslet

#pragma once
// Triangle meshes as binary PLY (binary_little_endian 1.0), the format MeshLab
// and Blender open directly:
//
//   element vertex N: float x, y, z; uchar red, green, blue
//   element face M:   list uchar int vertex_indices (always 3)

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet {

struct PlyMesh {
  std::vector<float> xyz;           // 3 per vertex
  std::vector<uint8_t> rgb;         // 3 per vertex, R G B
  std::vector<uint32_t> triangles;  // 3 vertex indices per face
};

// Writes only the vertices some triangle uses, re-indexed in their original
// order, so that unused vertices (pixels without depth) do not bloat the file.
// Inconsistent spans (sizes not multiples of 3, rgb not matching xyz, an index
// out of range) are programming errors and throw std::invalid_argument; I/O
// failures are returned as errors naming the path.
Status writePlyMesh(const std::filesystem::path& path, std::span<const float> xyz,
                    std::span<const uint8_t> rgb, std::span<const uint32_t> triangles);

// Reads back exactly the format writePlyMesh writes (comments allowed).
Result<PlyMesh> readPlyMesh(const std::filesystem::path& path);
// The same from the file's bytes; source_name is used in messages.
Result<PlyMesh> parsePlyMesh(std::string_view bytes, const std::string& source_name);

}  // namespace lenslet

#pragma once
// Triangle meshes as binary PLY (binary_little_endian 1.0), the format MeshLab
// and Blender open directly:
//
//   element vertex N: float x, y, z; uchar red, green, blue
//   element face M:   list uchar int vertex_indices (always 3)
//
// pipeline/io/mesh_reader.h reads it back (with every other PLY and OBJ).

#include <cstdint>
#include <filesystem>
#include <span>

#include "pipeline/core/result.h"

namespace lenslet {

// Writes only the vertices some triangle uses, re-indexed in their original
// order, so that unused vertices (pixels without depth) do not bloat the file.
// Inconsistent spans (sizes not multiples of 3, rgb not matching xyz, an index
// out of range) are programming errors and throw std::invalid_argument; I/O
// failures are returned as errors naming the path.
Status writePlyMesh(const std::filesystem::path& path, std::span<const float> xyz,
                    std::span<const uint8_t> rgb, std::span<const uint32_t> triangles);

}  // namespace lenslet

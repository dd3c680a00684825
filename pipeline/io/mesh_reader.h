#pragma once
// Triangle meshes, read from the two formats that modelling tools export by
// default (the simulator's world, and the PLY that ply_writer.h writes):
//
// - PLY, `format ascii 1.0` or `format binary_little_endian 1.0`. Element
//   `vertex` with x, y, z (any numeric type), optionally texture coordinates
//   (u/v, s/t, texture_u/texture_v or texture_s/texture_t) and colour
//   (red, green, blue: uchar 0-255, or float/double 0-1); element `face` with
//   a list `vertex_indices` (or `vertex_index`). Polygons are fanned into
//   triangles; other elements and properties are read and ignored.
// - Wavefront OBJ: `v x y z [r g b]`, `vt u v`, `f a a/b a/b/c a//c`
//   (negative indices count from the end); other statements are ignored.
//
// Texture coordinates in both formats have v pointing up (OpenGL's
// convention); they are returned in image convention, v down (v_image =
// 1 - v_file), the way the simulator's textures are addressed.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet {

struct MeshData {
  std::vector<float> xyz;           // 3 per vertex, in the file's units
  std::vector<float> uv;            // empty, or 2 per vertex (image convention: v down)
  std::vector<uint8_t> bgr;         // empty, or 3 per vertex, B G R
  std::vector<uint32_t> triangles;  // 3 vertex indices per triangle

  size_t vertexCount() const { return xyz.size() / 3; }
  size_t triangleCount() const { return triangles.size() / 3; }
};

// source_name is used in messages (normally the path).
Result<MeshData> parsePly(std::string_view bytes, const std::string& source_name);
Result<MeshData> parseObj(std::string_view text, const std::string& source_name);

// By extension (.ply or .obj, any case). Errors name the file and, where it
// applies, the line or element.
Result<MeshData> loadMeshFile(const std::filesystem::path& path);

}  // namespace lenslet

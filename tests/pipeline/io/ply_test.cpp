#include "pipeline/io/ply_writer.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/io/mesh_reader.h"

namespace lenslet {
namespace {

::testing::AssertionResult hasText(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "'" << message << "' does not contain '" << part << "'";
}

std::filesystem::path tempDir() {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "lenslet_ply_writer_test";
  std::filesystem::create_directories(dir);
  return dir;
}

std::string fileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream contents;
  contents << in.rdbuf();
  return contents.str();
}

// Five vertices, vertex 2 used by no triangle (a pixel without depth).
const std::vector<float> kXyz = {0, 0, 500, 10, 0, 500, 99, 99, 99, 0, 10, 510, 10, 10, 520};
const std::vector<uint8_t> kRgb = {255, 0, 0, 0, 255, 0, 1, 2, 3, 0, 0, 255, 40, 50, 60};
const std::vector<uint32_t> kTriangles = {0, 1, 3, 1, 4, 3};

TEST(PlyWriter, WritesOnlyUsedVerticesAndReadsBack) {
  const std::filesystem::path file = tempDir() / "two_triangles.ply";
  const Status s = writePlyMesh(file, kXyz, kRgb, kTriangles);
  ASSERT_TRUE(s.ok()) << s.error().message;

  const std::string bytes = fileBytes(file);
  const std::string expected_header =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment written by lenslet\n"
      "element vertex 4\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property uchar red\n"
      "property uchar green\n"
      "property uchar blue\n"
      "element face 2\n"
      "property list uchar int vertex_indices\n"
      "end_header\n";
  ASSERT_GE(bytes.size(), expected_header.size());
  EXPECT_EQ(bytes.substr(0, expected_header.size()), expected_header);
  // 4 vertices of 15 bytes, 2 faces of 13.
  EXPECT_EQ(bytes.size(), expected_header.size() + 4 * 15 + 2 * 13);

  const Result<MeshData> mesh = loadMeshFile(file);
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->xyz, (std::vector<float>{0, 0, 500, 10, 0, 500, 0, 10, 510, 10, 10, 520}));
  // The reader hands colour over in OpenCV's order, B G R.
  EXPECT_EQ(mesh->bgr, (std::vector<uint8_t>{0, 0, 255, 0, 255, 0, 255, 0, 0, 60, 50, 40}));
  EXPECT_TRUE(mesh->uv.empty());
  // Old 3 -> 2 and 4 -> 3 once vertex 2 is gone.
  EXPECT_EQ(mesh->triangles, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
}

TEST(PlyWriter, WritesAnEmptyMesh) {
  const std::filesystem::path file = tempDir() / "empty.ply";
  ASSERT_TRUE(writePlyMesh(file, kXyz, kRgb, {}).ok());
  const Result<MeshData> mesh = loadMeshFile(file);
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_TRUE(mesh->xyz.empty());
  EXPECT_TRUE(mesh->triangles.empty());
}

TEST(PlyWriter, RefusesUnwritablePaths) {
  const std::filesystem::path nowhere = tempDir() / "no-such-folder" / "mesh.ply";
  const Status s = writePlyMesh(nowhere, kXyz, kRgb, kTriangles);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(hasText(s.error().message, nowhere.string()));

  const std::filesystem::path folder = tempDir() / "a_folder.ply";
  std::filesystem::create_directories(folder);
  const Status onto_folder = writePlyMesh(folder, kXyz, kRgb, kTriangles);
  ASSERT_FALSE(onto_folder.ok());
  EXPECT_TRUE(hasText(onto_folder.error().message, folder.string()));
}

TEST(PlyWriter, InconsistentInputIsAProgrammingError) {
  const std::filesystem::path file = tempDir() / "never.ply";
  EXPECT_THROW((void)writePlyMesh(file, kXyz, std::vector<uint8_t>{1, 2, 3}, kTriangles),
               std::invalid_argument);
  EXPECT_THROW((void)writePlyMesh(file, kXyz, kRgb, std::vector<uint32_t>{0, 1, 5}),
               std::invalid_argument);
  EXPECT_THROW((void)writePlyMesh(file, kXyz, kRgb, std::vector<uint32_t>{0, 1}),
               std::invalid_argument);
}

TEST(PlyWriter, ReadRefusesOtherFilesNamingThePath) {
  const std::filesystem::path dir = tempDir();
  const std::filesystem::path good = dir / "good.ply";
  ASSERT_TRUE(writePlyMesh(good, kXyz, kRgb, kTriangles).ok());
  const std::string bytes = fileBytes(good);

  const std::filesystem::path truncated = dir / "truncated.ply";
  std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() - 5);
  const Result<MeshData> short_mesh = loadMeshFile(truncated);
  ASSERT_FALSE(short_mesh.ok());
  EXPECT_TRUE(hasText(short_mesh.error().message, truncated.string()));

  const std::filesystem::path big_endian = dir / "big_endian.ply";
  std::ofstream(big_endian, std::ios::binary)
      << "ply\nformat binary_big_endian 1.0\nelement vertex 0\nelement face 0\nend_header\n";
  const Result<MeshData> big_endian_mesh = loadMeshFile(big_endian);
  ASSERT_FALSE(big_endian_mesh.ok());
  EXPECT_TRUE(hasText(big_endian_mesh.error().message, big_endian.string()));

  const Result<MeshData> missing = loadMeshFile(dir / "missing.ply");
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(hasText(missing.error().message, "missing.ply"));
}

}  // namespace
}  // namespace lenslet

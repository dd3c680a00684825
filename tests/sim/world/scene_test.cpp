// Scene files of the simulator: the strict parser (errors name file, line and
// key), mesh files (PLY ascii / binary, OBJ), poses over time and the
// built-in scenes.

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/io/mesh_reader.h"
#include "sim/world/scene_description.h"
#include "sim/world/world_tracer.h"

namespace lenslet::sim {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test under the system's temporary directory.
fs::path scratchDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("lenslet_sim_world_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void writeFile(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

std::string errorOf(std::string_view toml, const fs::path& base = {}) {
  Result<SceneDescription> scene = parseScene(toml, "test.toml", base);
  EXPECT_FALSE(scene.ok()) << "parsed although it should not have";
  return scene.ok() ? std::string() : scene.error().message;
}

constexpr std::string_view kMinimal = R"(name = "one ball"
[[object]]
name = "ball"
type = "sphere"
radius_mm = 100
pose = { position_mm = [0, 0, 1000] }
)";

TEST(SimWorldScene, MinimalSceneParsesWithDefaults) {
  Result<SceneDescription> scene = parseScene(kMinimal, "test.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  ASSERT_EQ(scene->objects.size(), 1u);
  const ObjectDesc& ball = scene->objects[0];
  EXPECT_EQ(scene->name, "one ball");
  EXPECT_EQ(ball.name, "ball");
  EXPECT_EQ(ball.shape.kind, ShapeKind::Sphere);
  EXPECT_DOUBLE_EQ(ball.shape.radius_mm, 100.0);
  EXPECT_EQ(ball.shape.segments, 256);
  EXPECT_EQ(ball.texture.kind, TextureKind::Solid);
  EXPECT_EQ(ball.source_line, 2);
  EXPECT_EQ(scene->subject, std::vector<size_t>{0});
  EXPECT_FALSE(scene->hasMotion());
}

TEST(SimWorldScene, UnknownKeyNamesFileLineAndKey) {
  const std::string error = errorOf(R"([[object]]
type = "sphere"
radius_mm = 100
segmnets = 64
pose = { position_mm = [0, 0, 1000] }
)");
  EXPECT_NE(error.find("test.toml:4:"), std::string::npos) << error;
  EXPECT_NE(error.find("object[1].segmnets = 64: unknown key"), std::string::npos) << error;
  EXPECT_NE(error.find("unknown key"), std::string::npos) << error;

  // Inside an inline table, and at the top level.
  const std::string nested = errorOf(R"([[object]]
type = "box"
size_mm = [1, 2, 3]
pose = { position_mm = [0, 0, 1000], rotation = [0, 0, 0] }
)");
  EXPECT_NE(nested.find("test.toml:4:"), std::string::npos) << nested;
  EXPECT_NE(nested.find("object[1].pose.rotation = [0, 0, 0]: unknown key"), std::string::npos)
      << nested;
  const std::string top = errorOf("backgruond = 3\n" + std::string(kMinimal));
  EXPECT_NE(top.find("test.toml:1:"), std::string::npos) << top;
  EXPECT_NE(top.find("backgruond = 3: unknown key"), std::string::npos) << top;
}

TEST(SimWorldScene, WrongTypeNamesFileLineAndKey) {
  const std::string error = errorOf(R"([[object]]
type = "torus"
major_radius_mm = 100
minor_radius_mm = "thin"
pose = { position_mm = [0, 0, 1000] }
)");
  EXPECT_NE(error.find("test.toml:4:"), std::string::npos) << error;
  EXPECT_NE(error.find("object[1].minor_radius_mm = \"thin\""), std::string::npos) << error;
  EXPECT_NE(error.find("wrong type (a string); allowed a number"), std::string::npos) << error;

  const std::string color = errorOf(R"([[object]]
type = "plane"
width_mm = 10
height_mm = 10
pose = { position_mm = [0, 0, 1000] }

texture = { type = "checker", squares = 4, colors = ["#ff0000", [1, 2]] }
)");
  EXPECT_NE(color.find("test.toml:7:"), std::string::npos) << color;
  EXPECT_NE(color.find("object[1].texture.colors[2] = [1, 2]: wrong length (2 elements)"),
            std::string::npos)
      << color;
}

TEST(SimWorldScene, BadValuesAndMissingKeysAreRefused) {
  const std::string negative = errorOf(R"([[object]]
type = "sphere"
radius_mm = -5
pose = { position_mm = [0, 0, 1000] }
)");
  EXPECT_NE(negative.find("test.toml:3:13: object[1].radius_mm = -5: out of range; allowed > 0"),
            std::string::npos)
      << negative;

  const std::string missing = errorOf(R"([[object]]
type = "cylinder"
radius_mm = 5
pose = { position_mm = [0, 0, 1000] }
)");
  EXPECT_NE(missing.find("test.toml:1:"), std::string::npos) << missing;
  EXPECT_NE(missing.find("object[1].height_mm: missing"), std::string::npos) << missing;

  const std::string kind = errorOf(R"([[object]]
type = "cone"
pose = { position_mm = [0, 0, 1000] }
)");
  EXPECT_NE(kind.find("test.toml:2:8: object[1].type = \"cone\": not a choice"), std::string::npos)
      << kind;

  const std::string subject = errorOf(std::string(kMinimal).replace(0, 17, "subject = [\"bal\"]"));
  EXPECT_NE(subject.find("test.toml:1:12: subject[1] = \"bal\""), std::string::npos) << subject;

  const std::string duplicate = errorOf(
      std::string(kMinimal) + std::string(kMinimal).substr(std::strlen("name = \"one ball\"\n")));
  EXPECT_NE(duplicate.find("already used"), std::string::npos) << duplicate;

  const std::string syntax = errorOf("[[object]\n");
  EXPECT_NE(syntax.find("test.toml:1:"), std::string::npos) << syntax;
  EXPECT_NE(syntax.find("TOML syntax error"), std::string::npos) << syntax;
}

TEST(SimWorldScene, MissingMeshFileNamesFileLineKeyAndPath) {
  const fs::path dir = scratchDir("missing_mesh");
  writeFile(dir / "scene.toml", R"(# a scene with a mesh that is not there
[[object]]
name = "part"
type = "mesh"
file = "meshes/nope.ply"
pose = { position_mm = [0, 0, 1000] }
)");
  Result<SceneDescription> scene = loadSceneFile(dir / "scene.toml");
  ASSERT_FALSE(scene.ok());
  const std::string& error = scene.error().message;
  EXPECT_NE(error.find((dir / "scene.toml").string() + ":5:"), std::string::npos) << error;
  EXPECT_NE(error.find("object[1].file = \"meshes/nope.ply\""), std::string::npos) << error;
  EXPECT_NE(error.find((dir / "meshes" / "nope.ply").string()), std::string::npos) << error;

  // A texture image that is not there, likewise.
  writeFile(dir / "scene2.toml", R"([[object]]
type = "plane"
width_mm = 100
height_mm = 100
pose = { position_mm = [0, 0, 1000] }
texture = { type = "image", file = "wood.png" }
)");
  Result<SceneDescription> scene2 = loadSceneFile(dir / "scene2.toml");
  ASSERT_FALSE(scene2.ok());
  EXPECT_NE(scene2.error().message.find("scene2.toml:6:"), std::string::npos)
      << scene2.error().message;
  EXPECT_NE(scene2.error().message.find("object[1].texture.file = \"wood.png\""), std::string::npos)
      << scene2.error().message;
  EXPECT_NE(scene2.error().message.find("wood.png"), std::string::npos);
}

// Two triangles forming the unit square in z = 0, with uv and colours.
constexpr std::string_view kAsciiPly = R"(ply
format ascii 1.0
comment unit square
element vertex 4
property float x
property float y
property float z
property float s
property float t
property uchar red
property uchar green
property uchar blue
element face 1
property list uchar int vertex_indices
end_header
0 0 0 0 1 255 0 0
1 0 0 1 1 0 255 0
1 1 0 1 0 0 0 255
0 1 0 0 0 255 255 255
4 0 1 2 3
)";

std::string binaryPly() {
  std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nelement extra 1\nproperty short junk\n"
      "element face 1\nproperty list uchar uint vertex_indices\nend_header\n";
  const double xyz[9] = {0, 0, 0, 2, 0, 0, 0, 4, 0};
  std::string body(reinterpret_cast<const char*>(xyz), sizeof(xyz));
  const int16_t junk = 7;
  body.append(reinterpret_cast<const char*>(&junk), sizeof(junk));
  body.push_back(3);
  const uint32_t face[3] = {0, 1, 2};
  body.append(reinterpret_cast<const char*>(face), sizeof(face));
  return header + body;
}

TEST(SimWorldScene, PlyAndObjMeshesAreRead) {
  Result<MeshData> ascii = parsePly(kAsciiPly, "square.ply");
  ASSERT_TRUE(ascii.ok()) << ascii.error().message;
  EXPECT_EQ(ascii->vertexCount(), 4u);
  EXPECT_EQ(ascii->triangleCount(), 2u);  // the quad fanned into two triangles
  ASSERT_EQ(ascii->uv.size(), 8u);
  EXPECT_FLOAT_EQ(ascii->uv[1], 0.0f);  // t = 1 -> v = 0 (image convention)
  ASSERT_EQ(ascii->bgr.size(), 12u);
  EXPECT_EQ(ascii->bgr[2], 255);  // vertex 0 is red: B G R = 0 0 255
  EXPECT_EQ(ascii->bgr[0], 0);

  Result<MeshData> binary = parsePly(binaryPly(), "tri.ply");
  ASSERT_TRUE(binary.ok()) << binary.error().message;
  EXPECT_EQ(binary->triangleCount(), 1u);
  EXPECT_FLOAT_EQ(binary->xyz[7], 4.0f);
  EXPECT_TRUE(binary->uv.empty());

  Result<MeshData> bad = parsePly(
      std::string(kAsciiPly).replace(kAsciiPly.find("4 0 1 2 3"), 9, "4 0 1 2 9"), "square.ply");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("square.ply"), std::string::npos);

  Result<MeshData> obj = parseObj(R"(# a square, two uv charts
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
f 1/1 2/2 3/3 4/4
f -4/4 -2/3 -1/4
)",
                                  "square.obj");
  ASSERT_TRUE(obj.ok()) << obj.error().message;
  EXPECT_EQ(obj->triangleCount(), 3u);
  EXPECT_EQ(obj->vertexCount(), 5u);  // (v, vt) pairs are distinct vertices
  Result<MeshData> bad_obj = parseObj("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "bad.obj");
  ASSERT_FALSE(bad_obj.ok());
  EXPECT_NE(bad_obj.error().message.find("bad.obj:3:"), std::string::npos)
      << bad_obj.error().message;
}

TEST(SimWorldScene, MeshFilesLoadRelativeToTheSceneScaledAndRecentred) {
  const fs::path dir = scratchDir("meshes");
  fs::create_directories(dir / "m");
  writeFile(dir / "m" / "square.ply", std::string(kAsciiPly));
  writeFile(dir / "m" / "tri.ply", binaryPly());
  writeFile(dir / "m" / "tri.obj", "v 0 0 0 1 0 0\nv 10 0 0 1 0 0\nv 0 10 0 1 0 0\nf 1 2 3\n");
  writeFile(dir / "scene.toml", R"(
[[object]]
name = "square"
type = "mesh"
file = "m/square.ply"
scale = 100
pose = { position_mm = [0, 0, 1000] }

[[object]]
name = "tri"
type = "mesh"
file = "m/tri.ply"
recenter = false
pose = { position_mm = [0, 0, 1000] }
texture = { type = "solid", color = "#00ff00" }

[[object]]
name = "red"
type = "mesh"
file = "m/tri.obj"
pose = { position_mm = [0, 0, 900] }
)");
  Result<SceneDescription> scene = loadSceneFile(dir / "scene.toml");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const MeshData& square = *scene->objects[0].shape.mesh;
  EXPECT_FLOAT_EQ(square.xyz[0], -50.0f);  // (0 - 0.5) * 100: recentred, scaled
  EXPECT_FLOAT_EQ(square.xyz[6], 50.0f);
  EXPECT_EQ(scene->objects[0].texture.kind, TextureKind::VertexColor);  // file has colours
  EXPECT_FLOAT_EQ(scene->objects[1].shape.mesh->xyz[3], 2.0f);          // not recentred
  EXPECT_EQ(scene->objects[1].texture.kind, TextureKind::Solid);

  // Traced: the OBJ triangle's vertex colour (red) in front of the others.
  WorldTracer world(*scene, 0.0, 1);
  const auto hit = world.trace({-2, -2, 0}, normalized(Vec3{0, 0, 1}));
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->object, 2);
  EXPECT_NEAR(hit->t, 900.0, 1e-3);
  EXPECT_EQ(hit->color, cv::Vec3b(0, 0, 255));
}

TEST(SimWorldScene, AMeshWithoutFacesIsRefusedNamingTheFile) {
  // The mesh reader accepts a PLY without faces (the tool exports one for an
  // empty frame); a scene object needs a surface.
  const fs::path dir = scratchDir("faceless");
  writeFile(dir / "points.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n");
  writeFile(dir / "scene.toml", R"(
[[object]]
name = "dust"
type = "mesh"
file = "points.ply"
)");
  Result<SceneDescription> scene = loadSceneFile(dir / "scene.toml");
  ASSERT_FALSE(scene.ok());
  EXPECT_NE(scene.error().message.find("points.ply: mesh has no faces"), std::string::npos)
      << scene.error().message;
}

TEST(SimWorldScene, PosesFollowTheMotionOverTime) {
  Result<SceneDescription> scene = parseScene(R"(
[[object]]
name = "mover"
type = "box"
size_mm = [10, 10, 10]
pose = { position_mm = [0, 0, 1000], rotation_deg = [0, 0, 90] }
motion = { velocity_mm_s = [100, 0, 0], angular_velocity_deg_s = [0, 0, 90], oscillation = { amplitude_mm = [0, 0, 50], frequency_hz = 0.25 } }
)",
                                              "test.toml", {});
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const ObjectDesc& mover = scene->objects[0];
  EXPECT_TRUE(scene->hasMotion());
  const RigidTransform p0 = mover.poseAt(0.0);
  EXPECT_NEAR(p0.apply({1, 0, 0}).y, 1.0, 1e-12);  // rz = 90: x -> y
  const RigidTransform p1 = mover.poseAt(1.0);     // +100 mm in x, +50 mm in z, rz = 180
  EXPECT_NEAR(p1.translation_mm.x, 100.0, 1e-9);
  EXPECT_NEAR(p1.translation_mm.z, 1050.0, 1e-9);
  EXPECT_NEAR(p1.apply({1, 0, 0}).x, 99.0, 1e-9);

  WorldTracer world(*scene, 0.0, 1);
  EXPECT_NEAR(world.subjectCentre().x, 0.0, 1e-3);
  world.setTime(1.0);
  EXPECT_NEAR(world.subjectCentre().x, 100.0, 1e-3);
  EXPECT_NEAR(world.subjectCentre().z, 1050.0, 1e-3);
  const auto hit = world.trace({100, 0, 0}, {0, 0, 1});
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, 1045.0, 1e-3);
}

TEST(SimWorldScene, BuiltinScenesLoadWithSubjectsAtKinectDistance) {
  const auto names = builtinSceneNames();
  ASSERT_EQ(names, (std::vector<std::string>{"basic", "complicated", "multi", "visitor"}));
  EXPECT_EQ(paperSceneNames(), (std::vector<std::string>{"basic", "complicated", "multi"}));
  for (const std::string& name : names) {
    Result<SceneDescription> scene = builtinScene(name);
    ASSERT_TRUE(scene.ok()) << name << ": " << scene.error().message;
    EXPECT_EQ(scene->name, name);
    EXPECT_FALSE(scene->subject.empty());
    WorldTracer world(*scene, 0.0, 2);
    const double distance = norm(world.subjectCentre());
    EXPECT_GE(distance, 800.0) << name;
    EXPECT_LE(distance, 1500.0) << name;
    // Something is in front of the camera at the subject centre's direction.
    const auto hit = world.trace({}, normalized(world.subjectCentre()));
    ASSERT_TRUE(hit.has_value()) << name;
    EXPECT_FALSE(scene->objects[static_cast<size_t>(hit->object)].background) << name;
  }
  EXPECT_EQ(builtinScene("basic")->objects.size(), 2u);  // the box and the wall
  EXPECT_GE(builtinScene("multi")->subject.size(), 3u);
  EXPECT_FALSE(builtinScene("nope").ok());
}

TEST(SimWorldScene, ExampleSceneFileLoads) {
  const fs::path path = fs::path(LENSLET_SOURCE_DIR) / "sim" / "scenes" / "example.toml";
  Result<SceneDescription> scene = loadSceneFile(path);
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  EXPECT_EQ(scene->objects.size(), 7u);  // six objects and the wall
  EXPECT_TRUE(scene->hasMotion());
  const int pyramid = scene->find("pyramid");
  ASSERT_GE(pyramid, 0);
  EXPECT_EQ(scene->objects[static_cast<size_t>(pyramid)].shape.mesh->triangleCount(), 6u);
  WorldTracer world(*scene, 0.5, 2);
  const double distance = norm(world.subjectCentre());
  EXPECT_GT(distance, 800.0);
  EXPECT_LT(distance, 1500.0);
}

TEST(SimWorldScene, ImageTexturesAndHeightImagesAreRead) {
  const fs::path dir = scratchDir("images");
  cv::Mat texture(2, 2, CV_8UC3, cv::Scalar(10, 20, 30));
  texture.at<cv::Vec3b>(0, 1) = cv::Vec3b(200, 100, 50);
  ASSERT_TRUE(cv::imwrite((dir / "tex.png").string(), texture));
  cv::Mat relief(8, 8, CV_16UC1, cv::Scalar(65535));
  ASSERT_TRUE(cv::imwrite((dir / "relief.png").string(), relief));
  writeFile(dir / "scene.toml", R"(
[[object]]
name = "card"
type = "plane"
width_mm = 200
height_mm = 200
pose = { position_mm = [0, 0, 1000] }
texture = { type = "image", file = "tex.png" }

[[object]]
name = "terrain"
type = "heightfield"
width_mm = 400
depth_mm = 400
height_mm = 30
resolution = [8, 8]
height_image = "relief.png"
pose = { position_mm = [0, 500, 1500] }
)");
  Result<SceneDescription> scene = loadSceneFile(dir / "scene.toml");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  WorldTracer world(*scene, 0.0, 1);
  // The centre of the card's top-right quarter is the centre of the top-right texel.
  const auto hit = world.trace({0, 0, 0}, normalized(Vec3{50, -50, 1000}));
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->color, cv::Vec3b(200, 100, 50));
  // The 16-bit white relief lifts the terrain by its full 30 mm (y up = -y).
  EXPECT_NEAR(world.objectBounds(1).lo.y, 470.0, 1e-3);
}

}  // namespace
}  // namespace lenslet::sim

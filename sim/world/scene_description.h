#pragma once
// The simulator's synthetic world, as a scene file a user can write by hand.
// World frame = the simulated Kinect v2's DEPTH camera frame (OpenCV: x right,
// y down, z forward), millimetres, seconds, degrees.
//
// The parser is strict: unknown tables or keys, wrong types, missing keys and
// impossible values are refused with the file, line and key (for example
// "scene.toml:14: key 'object[1].radius_mm' must be > 0, found -3"). Files a
// scene refers to (meshes, images) are read while parsing, with paths
// relative to the scene file, so a parsed description is complete.
//
// Format (every key not marked optional is required):
//
//   name = "demo"                     # optional
//   description = "..."               # optional
//   subject = ["ball", "crate"]       # optional: object names whose bounds'
//                                     # centre is the subject centre (default: all objects)
//
//   [background]                      # optional: a fronto-parallel wall
//   distance_mm = 2500                # its z
//   width_mm = 6000                   # optional (default 2.4 x distance)
//   height_mm = 4500                  # optional (default 1.8 x distance)
//   texture = { ... }                 # optional (default: grey noise)
//
//   [[object]]                        # one or more
//   name = "ball"                     # optional (default "object<index>"), unique
//   type = "sphere"                   # plane | box | sphere | cylinder | torus | heightfield |
//   mesh radius_mm = 120                   # the type's own keys, below pose = { position_mm = [0,
//   0, 1000], rotation_deg = [0, 30, 0] }  # rotation optional motion = { ... }                  #
//   optional, below texture = { ... }                 # optional (default: solid light grey), below
//
// Shapes, in the object's local frame (the pose maps it to the world):
//   plane:       width_mm, height_mm. In local z = 0, facing -z (the camera
//                at rotation 0); u along +x, v along +y.
//   box:         size_mm = [x, y, z], centred; every face carries the whole texture.
//   sphere:      radius_mm, segments (optional, 8-4096, default 256). Poles on the
//                y axis; the texture's centre faces -z.
//   cylinder:    radius_mm, height_mm, segments (optional). Axis = y, closed by caps.
//   torus:       major_radius_mm, minor_radius_mm (< major), segments (optional).
//                The ring lies in the local x-y plane (axis = z: the camera looks
//                through the hole at rotation 0).
//   heightfield: width_mm (x), depth_mm (z), height_mm (relief, towards -y = up),
//                resolution = [nx, nz] (optional grid cells, default [256, 256]),
//                and exactly one of
//                  height_image = "relief.png"   (grey, 8 or 16 bit; white = height_mm)
//                  waves = { wavelength_mm = [lx, lz] }
//                                  h = height_mm (0.5 + 0.25 sin(2 pi x/lx) + 0.25 cos(2 pi z/lz))
//                u along x, v along z (image row 0 and v = 0 at z = -depth_mm / 2).
//   mesh:        file = "part.ply" (PLY or OBJ, see pipeline/io/mesh_reader.h), scale (optional,
//                mm per file unit, default 1), recenter (optional bool, default
//                true: the bounding box's centre becomes the local origin).
//                Without texture coordinates in the file, u and v are projected
//                along z from the bounding box.
//
// pose(t), for t in seconds:
//   position(t) = position_mm + velocity_mm_s t + amplitude_mm sin(2 pi frequency_hz t + phase)
//   rotation(t) = R(rotation_deg + angular_velocity_deg_s t),  R(rx, ry, rz) = Rz Ry Rx
//   world = rotation(t) local + position(t)
//   motion = { velocity_mm_s = [..], angular_velocity_deg_s = [..],
//              oscillation = { amplitude_mm = [..], frequency_hz = 0.5, phase_deg = 0 } }
//   (every key optional)
//
// Textures (type = ...), addressed by (u, v) in [0, 1], v down, repeating:
//   solid:        color
//   image:        file = "wood.png" (read with cv::imread)
//   checker:      squares = 8 or [su, sv], colors = [a, b]
//   stripes:      period (in texture widths, e.g. 0.02 = 50 stripes), colors, angle_deg (optional)
//   text:         text = "...", colors = [ink, paper], rows (optional, lines per texture, default
//   24)
//                 drawn with cv::putText and repeated to fill the texture
//   gradient:     colors = [from, to], angle_deg (optional; 0 = left to right)
//   noise:        seed (optional), colors, feature_size (optional, texture widths, default 0.05),
//                 octaves (optional, 1-8, default 4); value noise
//   vertex_color: (mesh files with colours only) the file's per-vertex colours
//   Procedural kinds take resolution = 2048 or [w, h] (optional, 16-8192, default 2048).
//   Colours are "#rrggbb" or [r, g, b] with integers 0-255.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"
#include "pipeline/core/vec3.h"
#include "pipeline/io/mesh_reader.h"

namespace lenslet::sim {

enum class TextureKind { Solid, Image, Checker, Stripes, Text, Gradient, Noise, VertexColor };

struct TextureDesc {
  TextureKind kind = TextureKind::Solid;
  std::array<cv::Vec3b, 2> colors_bgr{cv::Vec3b(200, 200, 200), cv::Vec3b(40, 40, 40)};
  int width_px = 2048;  // procedural kinds: size of the rendered image
  int height_px = 2048;
  int squares_u = 8, squares_v = 8;      // checker
  double period = 0.05;                  // stripes, in texture widths
  double angle_deg = 0;                  // stripes, gradient
  std::string text;                      // text
  int text_rows = 24;                    // text
  uint64_t seed = 1;                     // noise
  double feature_size = 0.05;            // noise, in texture widths
  int octaves = 4;                       // noise
  std::filesystem::path file;            // image: resolved path
  std::shared_ptr<const cv::Mat> image;  // image: CV_8UC3 BGR, read while parsing
};

enum class ShapeKind { Plane, Box, Sphere, Cylinder, Torus, Heightfield, Mesh };

struct ShapeDesc {
  ShapeKind kind = ShapeKind::Box;
  double width_mm = 0;                              // plane, heightfield (x)
  double height_mm = 0;                             // plane (y), cylinder (y), heightfield (relief)
  double depth_mm = 0;                              // heightfield (z)
  Vec3 size_mm{};                                   // box
  double radius_mm = 0;                             // sphere, cylinder
  double major_radius_mm = 0, minor_radius_mm = 0;  // torus
  int segments = 256;                               // sphere, cylinder, torus
  // heightfield: a height map in [0, 1] (CV_32FC1), or waves when it is null
  std::shared_ptr<const cv::Mat> height_map;
  double wavelength_x_mm = 0, wavelength_z_mm = 0;
  int grid_x = 256, grid_z = 256;
  // mesh: in mm (scaled, recentred if asked), read while parsing
  std::shared_ptr<const MeshData> mesh;
  std::filesystem::path file;
};

struct Pose {
  Vec3 position_mm{};
  Vec3 rotation_deg{};  // R = Rz(rz) Ry(ry) Rx(rx)
};

struct Motion {
  Vec3 velocity_mm_s{};
  Vec3 angular_velocity_deg_s{};
  Vec3 amplitude_mm{};  // oscillation
  double frequency_hz = 0;
  double phase_deg = 0;
  bool moving() const;
};

// world = rotation local + translation_mm.
struct RigidTransform {
  Mat3 rotation = Mat3::identity();
  Vec3 translation_mm{};
  Vec3 apply(const Vec3& local) const { return rotation * local + translation_mm; }
};

// R = Rz(rz) Ry(ry) Rx(rx): rotate about x first, then y, then z (fixed axes).
Mat3 rotationFromEulerDeg(const Vec3& rotation_deg);

struct ObjectDesc {
  std::string name;
  ShapeDesc shape;
  TextureDesc texture;
  Pose pose;
  Motion motion;
  bool background = false;  // the scene's [background] wall
  int source_line = 0;      // where the object starts in its scene file

  RigidTransform poseAt(double t_seconds) const;
};

struct SceneDescription {
  std::string name;
  std::string description;
  std::string source;               // file path, or "builtin:<name>"
  std::vector<ObjectDesc> objects;  // the background wall, if any, is last
  std::vector<size_t> subject;      // indices into objects, never empty

  bool hasMotion() const;
  // Index of the object with this name, or -1.
  int find(std::string_view object_name) const;
};

// source_name is used in messages; relative file names are resolved against base_dir.
Result<SceneDescription> parseScene(std::string_view toml, const std::string& source_name,
                                    const std::filesystem::path& base_dir);
Result<SceneDescription> loadSceneFile(const std::filesystem::path& path);

// The built-in scenes, embedded as TOML text so that they work without
// files: after the seed paper's Fig. 12 ("basic", "complicated", "multi"),
// and the kiosk's demo subject ("visitor", head and shoulders at 1 m).
Result<SceneDescription> builtinScene(std::string_view name);
std::vector<std::string> builtinSceneNames();
// The paper's three, which `lenslet eval` compares with its Fig. 14.
std::vector<std::string> paperSceneNames();
// The TOML text of a built-in scene (empty if unknown), e.g. as a template.
std::string_view builtinSceneText(std::string_view name);

}  // namespace lenslet::sim

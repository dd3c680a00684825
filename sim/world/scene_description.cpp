#include "sim/world/scene_description.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <toml++/toml.h>

#include "pipeline/camera/frame_io.h"
#include "pipeline/core/strict_toml.h"
#include "pipeline/core/text_file.h"
#include "pipeline/core/toml_names.h"

namespace lenslet::sim {

namespace fs = std::filesystem;

bool Motion::moving() const {
  const Vec3 zero{};
  return !(velocity_mm_s == zero) || !(angular_velocity_deg_s == zero) ||
         (!(amplitude_mm == zero) && frequency_hz > 0);
}

Mat3 rotationFromEulerDeg(const Vec3& rotation_deg) {
  const double k = std::numbers::pi / 180.0;
  const double cx = std::cos(rotation_deg.x * k), sx = std::sin(rotation_deg.x * k);
  const double cy = std::cos(rotation_deg.y * k), sy = std::sin(rotation_deg.y * k);
  const double cz = std::cos(rotation_deg.z * k), sz = std::sin(rotation_deg.z * k);
  // Rz * Ry * Rx, row-major.
  return Mat3{{cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,  //
               sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,  //
               -sy, cy * sx, cy * cx}};
}

RigidTransform ObjectDesc::poseAt(double t) const {
  RigidTransform out;
  const double phase =
      2.0 * std::numbers::pi * motion.frequency_hz * t + motion.phase_deg * std::numbers::pi / 180;
  const double wave = motion.frequency_hz > 0 ? std::sin(phase) : 0.0;
  out.translation_mm = pose.position_mm + motion.velocity_mm_s * t + motion.amplitude_mm * wave;
  out.rotation = rotationFromEulerDeg(pose.rotation_deg + motion.angular_velocity_deg_s * t);
  return out;
}

bool SceneDescription::hasMotion() const {
  return std::any_of(objects.begin(), objects.end(),
                     [](const ObjectDesc& o) { return o.motion.moving(); });
}

int SceneDescription::find(std::string_view object_name) const {
  for (size_t k = 0; k < objects.size(); ++k) {
    if (objects[k].name == object_name) {
      return static_cast<int>(k);
    }
  }
  return -1;
}

namespace {

constexpr int kMinSegments = 8;
constexpr int kMaxSegments = 4096;
constexpr int kMinTexturePx = 16;
constexpr int kMaxTexturePx = 8192;
constexpr int kMaxGrid = 4096;
constexpr double kAny = std::numeric_limits<double>::infinity();

// A vector of 3 numbers: any finite ones, or each above 0.
bool readVec3(TomlReader& t, std::string_view key, Vec3& out, bool positive = false) {
  std::array<double, 3> v{};
  const bool ok = positive ? t.getPositive(key, v) : t.get(key, v, -kAny, kAny);
  if (ok) {
    out = {v[0], v[1], v[2]};
  }
  return ok;
}

// "#rrggbb" or [r, g, b]; as BGR.
void readColor(TomlReader& t, std::string_view key, cv::Vec3b& out) {
  constexpr std::string_view kAllowed = "a colour, \"#rrggbb\" or [r, g, b] (0 .. 255 each)";
  if (t.typeOf(key) == toml::node_type::string) {
    std::string text;
    t.get(key, text);
    bool ok = text.size() == 7 && text[0] == '#';
    for (size_t k = 1; ok && k < text.size(); ++k) {
      ok = std::isxdigit(static_cast<unsigned char>(text[k])) != 0;
    }
    if (!ok) {
      return t.fail(key, "not a colour; allowed " + std::string(kAllowed));
    }
    const unsigned long rgb = std::stoul(text.substr(1), nullptr, 16);
    out = cv::Vec3b(static_cast<uint8_t>(rgb & 0xFF), static_cast<uint8_t>((rgb >> 8) & 0xFF),
                    static_cast<uint8_t>((rgb >> 16) & 0xFF));
  } else if (t.typeOf(key) == toml::node_type::array) {
    std::array<int, 3> rgb{};
    if (t.get(key, rgb, 0, 255)) {
      out = cv::Vec3b(static_cast<uint8_t>(rgb[2]), static_cast<uint8_t>(rgb[1]),
                      static_cast<uint8_t>(rgb[0]));
    }
  } else {
    t.failType(key, kAllowed);
  }
}

// N or [a, b], each in lo .. hi.
void readPair(TomlReader& t, std::string_view key, int lo, int hi, int& a, int& b) {
  if (t.typeOf(key) == toml::node_type::integer) {
    if (t.get(key, a, lo, hi)) {
      b = a;
    }
    return;
  }
  std::array<int, 2> v{a, b};
  if (t.get(key, v, lo, hi)) {
    a = v[0];
    b = v[1];
  }
}

// A file named relative to the scene file; it must exist. Empty if not.
fs::path readExistingFile(TomlReader& t, std::string_view key, std::string_view what,
                          const fs::path& base_dir) {
  std::string name;
  if (!t.get(key, name, TomlEmpty::Refused)) {
    return {};
  }
  fs::path path(name);
  if (path.is_relative()) {
    path = base_dir / path;
  }
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    t.fail(key, fmt::format("names {} file '{}', which does not exist", what,
                            path.lexically_normal().string()));
    return {};
  }
  return path.lexically_normal();
}

// An image as stored (readImageFile) to 8-bit BGR, as cv::IMREAD_COLOR reads it.
Result<cv::Mat> toBgr8(cv::Mat image, const std::filesystem::path& file) {
  if (image.depth() == CV_16U) {
    image.convertTo(image, CV_8U, 1.0 / 257.0);
  }
  if (image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    return Error::configuration(
        fmt::format("image file '{}' is not 8- or 16-bit grey, BGR or BGRA", file.string()));
  }
  if (image.channels() == 1) {
    cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  }
  return image;
}

// An image as stored to one channel of 8 or 16 bits, as cv::IMREAD_GRAYSCALE
// | cv::IMREAD_ANYDEPTH reads it.
Result<cv::Mat> toGrey(cv::Mat image, const std::filesystem::path& file) {
  if ((image.depth() != CV_8U && image.depth() != CV_16U) ||
      (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    return Error::configuration(
        fmt::format("height image '{}' is not 8- or 16-bit grey, BGR or BGRA", file.string()));
  }
  if (image.channels() == 3) {
    cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
  }
  return image;
}

enum class ImageUse { Colour, Heights };

// Through our own image reader, which prints nothing of its own on a damaged
// file (readImageFile).
std::shared_ptr<const cv::Mat> readImage(TomlReader& t, std::string_view key, const fs::path& file,
                                         ImageUse use) {
  Result<cv::Mat> image =
      readImageFile(file, use == ImageUse::Colour ? "image file" : "height image");
  if (image) {
    image = use == ImageUse::Colour ? toBgr8(std::move(image).value(), file)
                                    : toGrey(std::move(image).value(), file);
  }
  if (!image) {
    t.fail(key, fmt::format("names an image that cannot be used: {}", image.error().message));
    return nullptr;
  }
  return std::make_shared<const cv::Mat>(std::move(image).value());
}

void readTexture(TomlReader& t, const MeshData* mesh, const fs::path& base_dir, TextureDesc& tex) {
  if (!t.require("type") || !t.choice<TextureKind>("type",
                                                   {{"solid", TextureKind::Solid},
                                                    {"image", TextureKind::Image},
                                                    {"checker", TextureKind::Checker},
                                                    {"stripes", TextureKind::Stripes},
                                                    {"text", TextureKind::Text},
                                                    {"gradient", TextureKind::Gradient},
                                                    {"noise", TextureKind::Noise},
                                                    {"vertex_color", TextureKind::VertexColor}},
                                                   tex.kind)) {
    return;
  }
  const auto colors = [&] {
    TomlReader list = t.array("colors", 2, 2, "an array of 2 colours");
    readColor(list, "1", tex.colors_bgr[0]);
    readColor(list, "2", tex.colors_bgr[1]);
  };
  const auto resolution = [&] {
    readPair(t, "resolution", kMinTexturePx, kMaxTexturePx, tex.width_px, tex.height_px);
  };
  switch (tex.kind) {
    case TextureKind::Solid:
      t.need("color");
      readColor(t, "color", tex.colors_bgr[0]);
      tex.colors_bgr[1] = tex.colors_bgr[0];
      break;
    case TextureKind::Image:
      t.need("file");
      tex.file = readExistingFile(t, "file", "image", base_dir);
      if (!tex.file.empty()) {
        tex.image = readImage(t, "file", tex.file, ImageUse::Colour);
      }
      break;
    case TextureKind::Checker:
      t.need("squares");
      t.need("colors");
      readPair(t, "squares", 1, 4096, tex.squares_u, tex.squares_v);
      colors();
      resolution();
      break;
    case TextureKind::Stripes:
      t.need("period");
      t.need("colors");
      t.getPositive("period", tex.period, 1.0, "texture widths");
      colors();
      t.get("angle_deg", tex.angle_deg, -kAny, kAny, "degrees");
      resolution();
      break;
    case TextureKind::Text:
      t.need("text");
      t.need("colors");
      t.get("text", tex.text, TomlEmpty::Refused);
      colors();
      t.get("rows", tex.text_rows, 1, 512);
      resolution();
      break;
    case TextureKind::Gradient:
      t.need("colors");
      colors();
      t.get("angle_deg", tex.angle_deg, -kAny, kAny, "degrees");
      resolution();
      break;
    case TextureKind::Noise:
      t.need("colors");
      t.get("seed", tex.seed, 0, static_cast<uint64_t>(INT64_MAX));
      colors();
      t.getPositive("feature_size", tex.feature_size, 1.0, "texture widths");
      t.get("octaves", tex.octaves, 1, 8);
      resolution();
      break;
    case TextureKind::VertexColor:
      if (mesh == nullptr || mesh->bgr.empty()) {
        t.fail("type", "needs an object that is a mesh file with vertex colours");
      }
      break;
  }
}

void readPose(TomlReader& t, Pose& pose) {
  t.need("position_mm");
  readVec3(t, "position_mm", pose.position_mm);
  readVec3(t, "rotation_deg", pose.rotation_deg);
}

void readMotion(TomlReader& t, Motion& motion) {
  readVec3(t, "velocity_mm_s", motion.velocity_mm_s);
  readVec3(t, "angular_velocity_deg_s", motion.angular_velocity_deg_s);
  if (t.has("oscillation")) {
    TomlReader o = t.table("oscillation");
    o.need("amplitude_mm");
    o.need("frequency_hz");
    readVec3(o, "amplitude_mm", motion.amplitude_mm);
    o.getPositive("frequency_hz", motion.frequency_hz, kAny, "Hz");
    o.get("phase_deg", motion.phase_deg, -kAny, kAny, "degrees");
    [[maybe_unused]] const Status status = o.finish();
  }
}

// Scales and recentres a mesh read from a file; projects u, v along z if the
// file has none.
MeshData prepareMesh(MeshData mesh, double scale, bool recenter) {
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (size_t k = 0; k < mesh.vertexCount(); ++k) {
    const double x = mesh.xyz[3 * k], y = mesh.xyz[3 * k + 1], z = mesh.xyz[3 * k + 2];
    lo = {std::min(lo.x, x), std::min(lo.y, y), std::min(lo.z, z)};
    hi = {std::max(hi.x, x), std::max(hi.y, y), std::max(hi.z, z)};
  }
  const Vec3 centre = recenter ? (lo + hi) * 0.5 : Vec3{};
  const Vec3 extent = hi - lo;
  if (mesh.uv.empty()) {
    mesh.uv.resize(2 * mesh.vertexCount());
    for (size_t k = 0; k < mesh.vertexCount(); ++k) {
      mesh.uv[2 * k] = static_cast<float>(extent.x > 0 ? (mesh.xyz[3 * k] - lo.x) / extent.x : 0);
      mesh.uv[2 * k + 1] =
          static_cast<float>(extent.y > 0 ? (mesh.xyz[3 * k + 1] - lo.y) / extent.y : 0);
    }
  }
  for (size_t k = 0; k < mesh.vertexCount(); ++k) {
    mesh.xyz[3 * k] = static_cast<float>((mesh.xyz[3 * k] - centre.x) * scale);
    mesh.xyz[3 * k + 1] = static_cast<float>((mesh.xyz[3 * k + 1] - centre.y) * scale);
    mesh.xyz[3 * k + 2] = static_cast<float>((mesh.xyz[3 * k + 2] - centre.z) * scale);
  }
  return mesh;
}

void readShape(TomlReader& t, const fs::path& base_dir, ShapeDesc& shape) {
  const auto need = [&](std::string_view key, double& out, bool may_be_zero = false) {
    if (t.need(key)) {
      may_be_zero ? t.get(key, out, 0.0, kAny, "mm") : t.getPositive(key, out, kAny, "mm");
    }
  };
  const auto segments = [&] { t.get("segments", shape.segments, kMinSegments, kMaxSegments); };
  switch (shape.kind) {
    case ShapeKind::Plane:
      need("width_mm", shape.width_mm);
      need("height_mm", shape.height_mm);
      break;
    case ShapeKind::Box:
      t.need("size_mm");
      readVec3(t, "size_mm", shape.size_mm, true);
      break;
    case ShapeKind::Sphere:
      need("radius_mm", shape.radius_mm);
      segments();
      break;
    case ShapeKind::Cylinder:
      need("radius_mm", shape.radius_mm);
      need("height_mm", shape.height_mm);
      segments();
      break;
    case ShapeKind::Torus:
      need("major_radius_mm", shape.major_radius_mm);
      need("minor_radius_mm", shape.minor_radius_mm);
      if (!t.failed() && t.has("major_radius_mm") && t.has("minor_radius_mm") &&
          !(shape.minor_radius_mm < shape.major_radius_mm)) {
        t.fail("minor_radius_mm",
               fmt::format("must be smaller than {} = {}", t.dotted("major_radius_mm"),
                           formatTomlNumber(shape.major_radius_mm)));
      }
      segments();
      break;
    case ShapeKind::Heightfield: {
      need("width_mm", shape.width_mm);
      need("depth_mm", shape.depth_mm);
      need("height_mm", shape.height_mm, true);
      std::array<int, 2> grid{shape.grid_x, shape.grid_z};
      if (t.get("resolution", grid, 1, kMaxGrid)) {
        shape.grid_x = grid[0];
        shape.grid_z = grid[1];
      }
      if (t.failed()) {
        break;
      }
      if (t.has("height_image") == t.has("waves")) {
        t.failTable(fmt::format("needs exactly one of {} and {}", t.dotted("height_image"),
                                t.dotted("waves")));
        break;
      }
      if (t.has("height_image")) {
        shape.file = readExistingFile(t, "height_image", "height image", base_dir);
        if (shape.file.empty()) {
          break;
        }
        if (std::shared_ptr<const cv::Mat> raw =
                readImage(t, "height_image", shape.file, ImageUse::Heights)) {
          cv::Mat heights;
          raw->convertTo(heights, CV_32F, raw->depth() == CV_16U ? 1.0 / 65535.0 : 1.0 / 255.0);
          shape.height_map = std::make_shared<const cv::Mat>(std::move(heights));
        }
      } else {
        TomlReader waves = t.table("waves");
        std::array<double, 2> wavelength{};
        waves.need("wavelength_mm");
        if (waves.getPositive("wavelength_mm", wavelength, "mm")) {
          shape.wavelength_x_mm = wavelength[0];
          shape.wavelength_z_mm = wavelength[1];
        }
        [[maybe_unused]] const Status status = waves.finish();
      }
      break;
    }
    case ShapeKind::Mesh: {
      t.need("file");
      shape.file = readExistingFile(t, "file", "mesh", base_dir);
      double scale = 1.0;
      bool recenter = true;
      t.getPositive("scale", scale);
      t.get("recenter", recenter);
      if (t.failed() || shape.file.empty()) {
        break;
      }
      Result<MeshData> mesh = loadMeshFile(shape.file);
      if (!mesh) {
        t.fail("file", "names a mesh that cannot be read: " + mesh.error().message);
        break;
      }
      if (mesh->triangles.empty()) {
        t.fail("file",
               "names a mesh that cannot be read: " + shape.file.string() + ": mesh has no faces");
        break;
      }
      shape.mesh = std::make_shared<const MeshData>(prepareMesh(std::move(*mesh), scale, recenter));
      break;
    }
  }
}

// Object names default to object0, object1, ... (the names subject lists use).
void readObject(TomlReader& t, size_t index, const fs::path& base_dir, ObjectDesc& object) {
  object.name = fmt::format("object{}", index);
  if (t.get("name", object.name, TomlEmpty::Refused) && object.name == "background") {
    return t.fail("name", "is reserved for the [background] wall");
  }
  if (!t.require("type") || !t.choice<ShapeKind>("type",
                                                 {{"plane", ShapeKind::Plane},
                                                  {"box", ShapeKind::Box},
                                                  {"sphere", ShapeKind::Sphere},
                                                  {"cylinder", ShapeKind::Cylinder},
                                                  {"torus", ShapeKind::Torus},
                                                  {"heightfield", ShapeKind::Heightfield},
                                                  {"mesh", ShapeKind::Mesh}},
                                                 object.shape.kind)) {
    return;
  }
  readShape(t, base_dir, object.shape);
  if (t.need("pose")) {
    TomlReader pose = t.table("pose");
    readPose(pose, object.pose);
    [[maybe_unused]] const Status status = pose.finish();
  }
  if (t.has("motion")) {
    TomlReader motion = t.table("motion");
    readMotion(motion, object.motion);
    [[maybe_unused]] const Status status = motion.finish();
  }
  if (t.has("texture")) {
    TomlReader texture = t.table("texture");
    readTexture(texture, object.shape.mesh.get(), base_dir, object.texture);
    [[maybe_unused]] const Status status = texture.finish();
  } else if (object.shape.mesh && !object.shape.mesh->bgr.empty()) {
    object.texture.kind = TextureKind::VertexColor;
  }
}

void readBackground(TomlReader& t, const fs::path& base_dir, ObjectDesc& wall) {
  wall.name = "background";
  wall.background = true;
  wall.shape.kind = ShapeKind::Plane;
  double z = 0;
  t.need("distance_mm");
  if (t.getPositive("distance_mm", z, kAny, "mm")) {
    wall.pose.position_mm = {0, 0, z};
    wall.shape.width_mm = 2.4 * z;
    wall.shape.height_mm = 1.8 * z;
  }
  t.getPositive("width_mm", wall.shape.width_mm, kAny, "mm");
  t.getPositive("height_mm", wall.shape.height_mm, kAny, "mm");
  if (t.has("texture")) {
    TomlReader texture = t.table("texture");
    readTexture(texture, nullptr, base_dir, wall.texture);
    [[maybe_unused]] const Status status = texture.finish();
  } else {
    wall.texture.kind = TextureKind::Noise;
    wall.texture.colors_bgr = {cv::Vec3b(150, 150, 150), cv::Vec3b(90, 90, 90)};
    wall.texture.width_px = wall.texture.height_px = 1024;
    wall.texture.feature_size = 0.02;
  }
}

int sourceLine(const TomlReader& t) {
  return t.tableNode() ? static_cast<int>(t.tableNode()->source().begin.line) : 0;
}

}  // namespace

Result<SceneDescription> parseScene(std::string_view text, const std::string& source_name,
                                    const fs::path& base_dir) {
  auto document = parseTomlDocument(text, source_name);
  if (!document) {
    return document.error();
  }
  const toml::table root_table = std::move(document).value();
  TomlReader root(&root_table, source_name);

  SceneDescription scene;
  scene.source = source_name;
  root.get("name", scene.name);
  root.get("description", scene.description);
  const bool has_subject = root.has("subject");
  TomlReader subject = root.array("subject", 1, SIZE_MAX, "an array of object names");
  TomlReader background = root.table("background");
  std::vector<TomlReader> objects = root.tables("object");
  // Unknown keys first: a misspelt table would otherwise read as one left out.
  [[maybe_unused]] Status status = root.finish();
  if (root.require("object", "a scene needs at least one [[object]]") && objects.empty()) {
    root.fail("object", "must hold at least one [[object]] table");
  }
  for (size_t k = 0; k < objects.size() && !root.failed(); ++k) {
    ObjectDesc object;
    object.source_line = sourceLine(objects[k]);
    readObject(objects[k], k, base_dir, object);
    status = objects[k].finish();
    if (!root.failed() && scene.find(object.name) >= 0) {
      objects[k].fail("name", "is already used by another object");
    }
    scene.objects.push_back(std::move(object));
  }
  if (background.present() && !root.failed()) {
    ObjectDesc wall;
    wall.source_line = sourceLine(background);
    readBackground(background, base_dir, wall);
    status = background.finish();
    scene.objects.push_back(std::move(wall));
  }
  if (has_subject) {
    for (const std::string& key : subject.keys()) {
      std::string name;
      if (!subject.get(key, name)) {
        break;
      }
      const int index = scene.find(name);
      if (index < 0) {
        subject.fail(key, "names no object");
        break;
      }
      if (std::find(scene.subject.begin(), scene.subject.end(), static_cast<size_t>(index)) ==
          scene.subject.end()) {
        scene.subject.push_back(static_cast<size_t>(index));
      }
    }
  } else {
    for (size_t k = 0; k < scene.objects.size(); ++k) {
      if (!scene.objects[k].background) {
        scene.subject.push_back(k);
      }
    }
  }
  if (Status s = root.status(); !s) {
    return s.error();
  }
  return scene;
}

Result<SceneDescription> loadSceneFile(const fs::path& path) {
  Result<std::string> text = readTextFile(path, "scene file");
  if (!text) {
    return text.error();
  }
  return parseScene(*text, path.string(), path.parent_path());
}

}  // namespace lenslet::sim

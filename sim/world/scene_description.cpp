#include "sim/world/scene_description.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <toml++/toml.h>

#include "pipeline/camera/frame_io.h"
#include "pipeline/core/toml_names.h"

// Assigns the value of a Result-returning expression or returns its error.
#define LENSLET_SIM_ASSIGN(lhs, expr) \
  do {                                \
    auto result_ = (expr);            \
    if (!result_) {                   \
      return result_.error();         \
    }                                 \
    lhs = std::move(*result_);        \
  } while (false)

// Returns the error of a Status-returning expression.
#define LENSLET_SIM_CHECK(expr) \
  do {                          \
    Status status_ = (expr);    \
    if (!status_) {             \
      return status_.error();   \
    }                           \
  } while (false)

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

std::string_view typeName(const toml::node& node) {
  return tomlTypeName(node.type());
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

std::string joinKey(std::string_view prefix, std::string_view key) {
  return joinTomlKey(prefix, key);
}

// Says where every problem is: source file, line, full key.
class Checker {
 public:
  Checker(const std::string& source, fs::path base_dir)
      : source_(source), base_dir_(std::move(base_dir)) {}

  const std::string& source() const { return source_; }

  Error at(const toml::node& node, std::string_view key, std::string_view problem) const {
    return Error::configuration(
        fmt::format("{}:{}: key '{}' {}", source_, node.source().begin.line, key, problem));
  }

  Status onlyKeys(const toml::table& table, std::string_view prefix,
                  const std::vector<std::string_view>& allowed) const {
    for (auto&& [key, node] : table) {
      if (std::find(allowed.begin(), allowed.end(), key.str()) == allowed.end()) {
        std::string list;
        for (std::string_view a : allowed) {
          list += list.empty() ? "" : ", ";
          list += a;
        }
        return Error::configuration(fmt::format("{}:{}: unknown key '{}' (allowed here: {})",
                                                source_, key.source().begin.line,
                                                joinKey(prefix, key.str()), list));
      }
    }
    return Ok{};
  }

  Result<const toml::node*> require(const toml::table& table, std::string_view prefix,
                                    std::string_view key) const {
    if (const toml::node* node = table.get(key)) {
      return node;
    }
    return Error::configuration(fmt::format("{}:{}: missing required key '{}'", source_,
                                            table.source().begin.line, joinKey(prefix, key)));
  }

  Result<const toml::table*> table(const toml::node& node, std::string_view key) const {
    if (const toml::table* t = node.as_table()) {
      return t;
    }
    return at(node, key, fmt::format("must be a table, found {}", typeName(node)));
  }

  Result<double> number(const toml::node& node, std::string_view key) const {
    double value = 0;
    if (const auto* i = node.as_integer()) {
      value = static_cast<double>(i->get());
    } else if (const auto* f = node.as_floating_point()) {
      value = f->get();
    } else {
      return at(node, key, fmt::format("must be a number, found {}", typeName(node)));
    }
    if (!std::isfinite(value)) {
      return at(node, key, fmt::format("must be finite, found {}", value));
    }
    return value;
  }

  Result<double> positive(const toml::node& node, std::string_view key) const {
    Result<double> value = number(node, key);
    if (value.ok() && !(*value > 0.0)) {
      return at(node, key, fmt::format("must be > 0, found {}", *value));
    }
    return value;
  }

  Result<double> nonNegative(const toml::node& node, std::string_view key) const {
    Result<double> value = number(node, key);
    if (value.ok() && *value < 0.0) {
      return at(node, key, fmt::format("must be >= 0, found {}", *value));
    }
    return value;
  }

  Result<int64_t> integer(const toml::node& node, std::string_view key, int64_t lo,
                          int64_t hi) const {
    const auto* i = node.as_integer();
    if (i == nullptr) {
      return at(node, key, fmt::format("must be an integer, found {}", typeName(node)));
    }
    if (i->get() < lo || i->get() > hi) {
      return at(node, key, fmt::format("must be between {} and {}, found {}", lo, hi, i->get()));
    }
    return i->get();
  }

  Result<std::string> string(const toml::node& node, std::string_view key) const {
    if (const auto* s = node.as_string()) {
      return s->get();
    }
    return at(node, key, fmt::format("must be a string, found {}", typeName(node)));
  }

  Result<bool> boolean(const toml::node& node, std::string_view key) const {
    if (const auto* b = node.as_boolean()) {
      return b->get();
    }
    return at(node, key, fmt::format("must be a boolean, found {}", typeName(node)));
  }

  Result<const toml::array*> array(const toml::node& node, std::string_view key, size_t size,
                                   std::string_view what) const {
    const toml::array* a = node.as_array();
    if (a == nullptr) {
      return at(node, key, fmt::format("must be an array of {}, found {}", what, typeName(node)));
    }
    if (size != 0 && a->size() != size) {
      return at(node, key,
                fmt::format("must be an array of {}, found {} element(s)", what, a->size()));
    }
    return a;
  }

  Result<Vec3> vec3(const toml::node& node, std::string_view key, bool positive_only) const {
    const toml::array* a = nullptr;
    LENSLET_SIM_ASSIGN(a, array(node, key, 3, "3 numbers"));
    double v[3];
    for (size_t k = 0; k < 3; ++k) {
      const std::string element = fmt::format("{}[{}]", key, k);
      LENSLET_SIM_ASSIGN(
          v[k], positive_only ? positive(*a->get(k), element) : number(*a->get(k), element));
    }
    return Vec3{v[0], v[1], v[2]};
  }

  // "#rrggbb" or [r, g, b]; returned as BGR.
  Result<cv::Vec3b> color(const toml::node& node, std::string_view key) const {
    if (const auto* s = node.as_string()) {
      const std::string& text = s->get();
      bool ok = text.size() == 7 && text[0] == '#';
      for (size_t k = 1; ok && k < text.size(); ++k) {
        ok = std::isxdigit(static_cast<unsigned char>(text[k])) != 0;
      }
      if (!ok) {
        return at(node, key, fmt::format("must be a colour \"#rrggbb\", found \"{}\"", text));
      }
      const unsigned long rgb = std::stoul(text.substr(1), nullptr, 16);
      return cv::Vec3b(static_cast<uint8_t>(rgb & 0xFF), static_cast<uint8_t>((rgb >> 8) & 0xFF),
                       static_cast<uint8_t>((rgb >> 16) & 0xFF));
    }
    if (node.as_array() == nullptr) {
      return at(
          node, key,
          fmt::format("must be a colour (\"#rrggbb\" or [r, g, b]), found {}", typeName(node)));
    }
    const toml::array* a = nullptr;
    LENSLET_SIM_ASSIGN(a, array(node, key, 3, "3 integers 0-255 (r, g, b)"));
    int64_t c[3];
    for (size_t k = 0; k < 3; ++k) {
      LENSLET_SIM_ASSIGN(c[k], integer(*a->get(k), fmt::format("{}[{}]", key, k), 0, 255));
    }
    return cv::Vec3b(static_cast<uint8_t>(c[2]), static_cast<uint8_t>(c[1]),
                     static_cast<uint8_t>(c[0]));
  }

  // A file named relative to the scene file; it must exist.
  Result<fs::path> existingFile(const toml::node& node, std::string_view key,
                                std::string_view what) const {
    std::string name;
    LENSLET_SIM_ASSIGN(name, string(node, key));
    if (name.empty()) {
      return at(node, key, fmt::format("must name a {} file, found an empty string", what));
    }
    fs::path path(name);
    if (path.is_relative()) {
      path = base_dir_ / path;
    }
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
      return at(node, key,
                fmt::format("names {} file '{}', which does not exist", what,
                            path.lexically_normal().string()));
    }
    return path.lexically_normal();
  }

 private:
  const std::string& source_;
  fs::path base_dir_;
};

std::vector<std::string_view> keys(std::initializer_list<std::string_view> a,
                                   std::initializer_list<std::string_view> b = {}) {
  std::vector<std::string_view> out(a);
  out.insert(out.end(), b);
  return out;
}

// resolution = N or [w, h].
Status parseResolution(const Checker& c, const toml::node& node, const std::string& key,
                       TextureDesc& tex) {
  if (node.is_integer()) {
    int64_t n = 0;
    LENSLET_SIM_ASSIGN(n, c.integer(node, key, kMinTexturePx, kMaxTexturePx));
    tex.width_px = tex.height_px = static_cast<int>(n);
    return Ok{};
  }
  const toml::array* a = nullptr;
  LENSLET_SIM_ASSIGN(a, c.array(node, key, 2, "2 integers (width, height) or one integer"));
  int64_t w = 0, h = 0;
  LENSLET_SIM_ASSIGN(w, c.integer(*a->get(0), key + "[0]", kMinTexturePx, kMaxTexturePx));
  LENSLET_SIM_ASSIGN(h, c.integer(*a->get(1), key + "[1]", kMinTexturePx, kMaxTexturePx));
  tex.width_px = static_cast<int>(w);
  tex.height_px = static_cast<int>(h);
  return Ok{};
}

Status parseColors(const Checker& c, const toml::node& node, const std::string& key,
                   TextureDesc& tex) {
  const toml::array* a = nullptr;
  LENSLET_SIM_ASSIGN(a, c.array(node, key, 2, "2 colours"));
  for (size_t k = 0; k < 2; ++k) {
    LENSLET_SIM_ASSIGN(tex.colors_bgr[k], c.color(*a->get(k), fmt::format("{}[{}]", key, k)));
  }
  return Ok{};
}

Result<TextureDesc> parseTexture(const Checker& c, const toml::node& node,
                                 const std::string& prefix, const MeshData* mesh) {
  const toml::table* t = nullptr;
  LENSLET_SIM_ASSIGN(t, c.table(node, prefix));
  const toml::node* type_node = nullptr;
  LENSLET_SIM_ASSIGN(type_node, c.require(*t, prefix, "type"));
  std::string type;
  LENSLET_SIM_ASSIGN(type, c.string(*type_node, joinKey(prefix, "type")));

  TextureDesc tex;
  std::vector<std::string_view> allowed;
  std::vector<std::string_view> required;
  if (type == "solid") {
    tex.kind = TextureKind::Solid;
    allowed = keys({"type", "color"});
    required = {"color"};
  } else if (type == "image") {
    tex.kind = TextureKind::Image;
    allowed = keys({"type", "file"});
    required = {"file"};
  } else if (type == "checker") {
    tex.kind = TextureKind::Checker;
    allowed = keys({"type", "squares", "colors", "resolution"});
    required = {"squares", "colors"};
  } else if (type == "stripes") {
    tex.kind = TextureKind::Stripes;
    allowed = keys({"type", "period", "colors", "angle_deg", "resolution"});
    required = {"period", "colors"};
  } else if (type == "text") {
    tex.kind = TextureKind::Text;
    allowed = keys({"type", "text", "colors", "rows", "resolution"});
    required = {"text", "colors"};
  } else if (type == "gradient") {
    tex.kind = TextureKind::Gradient;
    allowed = keys({"type", "colors", "angle_deg", "resolution"});
    required = {"colors"};
  } else if (type == "noise") {
    tex.kind = TextureKind::Noise;
    allowed = keys({"type", "seed", "colors", "feature_size", "octaves", "resolution"});
    required = {"colors"};
  } else if (type == "vertex_color") {
    tex.kind = TextureKind::VertexColor;
    allowed = keys({"type"});
    if (mesh == nullptr || mesh->bgr.empty()) {
      return c.at(*type_node, joinKey(prefix, "type"),
                  "is \"vertex_color\", but the object is not a mesh file with vertex colours");
    }
  } else {
    return c.at(*type_node, joinKey(prefix, "type"),
                fmt::format("must be one of solid, image, checker, stripes, text, gradient, "
                            "noise, vertex_color; found \"{}\"",
                            type));
  }
  LENSLET_SIM_CHECK(c.onlyKeys(*t, prefix, allowed));
  for (std::string_view key : required) {
    const toml::node* unused = nullptr;
    LENSLET_SIM_ASSIGN(unused, c.require(*t, prefix, key));
    (void)unused;
  }

  for (auto&& [key_node, value] : *t) {
    const std::string_view key = key_node.str();
    const std::string full = joinKey(prefix, key);
    if (key == "type") {
      continue;
    }
    if (key == "color") {
      LENSLET_SIM_ASSIGN(tex.colors_bgr[0], c.color(value, full));
      tex.colors_bgr[1] = tex.colors_bgr[0];
    } else if (key == "colors") {
      LENSLET_SIM_CHECK(parseColors(c, value, full, tex));
    } else if (key == "resolution") {
      LENSLET_SIM_CHECK(parseResolution(c, value, full, tex));
    } else if (key == "file") {
      LENSLET_SIM_ASSIGN(tex.file, c.existingFile(value, full, "image"));
      Result<cv::Mat> image = readImageFile(tex.file, "image file");
      if (image) {
        image = toBgr8(std::move(image).value(), tex.file);
      }
      if (!image) {
        return c.at(value, full,
                    fmt::format("names an image that cannot be used: {}", image.error().message));
      }
      tex.image = std::make_shared<const cv::Mat>(std::move(image).value());
    } else if (key == "squares") {
      if (value.is_integer()) {
        int64_t n = 0;
        LENSLET_SIM_ASSIGN(n, c.integer(value, full, 1, 4096));
        tex.squares_u = tex.squares_v = static_cast<int>(n);
      } else {
        const toml::array* a = nullptr;
        LENSLET_SIM_ASSIGN(a, c.array(value, full, 2, "2 integers (su, sv) or one integer"));
        int64_t su = 0, sv = 0;
        LENSLET_SIM_ASSIGN(su, c.integer(*a->get(0), full + "[0]", 1, 4096));
        LENSLET_SIM_ASSIGN(sv, c.integer(*a->get(1), full + "[1]", 1, 4096));
        tex.squares_u = static_cast<int>(su);
        tex.squares_v = static_cast<int>(sv);
      }
    } else if (key == "period") {
      LENSLET_SIM_ASSIGN(tex.period, c.positive(value, full));
      if (tex.period > 1.0) {
        return c.at(value, full,
                    fmt::format("must be <= 1 (texture widths), found {}", tex.period));
      }
    } else if (key == "angle_deg") {
      LENSLET_SIM_ASSIGN(tex.angle_deg, c.number(value, full));
    } else if (key == "text") {
      LENSLET_SIM_ASSIGN(tex.text, c.string(value, full));
      if (tex.text.empty()) {
        return c.at(value, full, "must not be empty");
      }
    } else if (key == "rows") {
      int64_t rows = 0;
      LENSLET_SIM_ASSIGN(rows, c.integer(value, full, 1, 512));
      tex.text_rows = static_cast<int>(rows);
    } else if (key == "seed") {
      int64_t seed = 0;
      LENSLET_SIM_ASSIGN(seed, c.integer(value, full, 0, INT64_MAX));
      tex.seed = static_cast<uint64_t>(seed);
    } else if (key == "feature_size") {
      LENSLET_SIM_ASSIGN(tex.feature_size, c.positive(value, full));
      if (tex.feature_size > 1.0) {
        return c.at(value, full,
                    fmt::format("must be <= 1 (texture widths), found {}", tex.feature_size));
      }
    } else if (key == "octaves") {
      int64_t octaves = 0;
      LENSLET_SIM_ASSIGN(octaves, c.integer(value, full, 1, 8));
      tex.octaves = static_cast<int>(octaves);
    }
  }
  return tex;
}

Result<Pose> parsePose(const Checker& c, const toml::node& node, const std::string& prefix) {
  const toml::table* t = nullptr;
  LENSLET_SIM_ASSIGN(t, c.table(node, prefix));
  LENSLET_SIM_CHECK(c.onlyKeys(*t, prefix, keys({"position_mm", "rotation_deg"})));
  Pose pose;
  const toml::node* position = nullptr;
  LENSLET_SIM_ASSIGN(position, c.require(*t, prefix, "position_mm"));
  LENSLET_SIM_ASSIGN(pose.position_mm, c.vec3(*position, joinKey(prefix, "position_mm"), false));
  if (const toml::node* rotation = t->get("rotation_deg")) {
    LENSLET_SIM_ASSIGN(pose.rotation_deg,
                       c.vec3(*rotation, joinKey(prefix, "rotation_deg"), false));
  }
  return pose;
}

Result<Motion> parseMotion(const Checker& c, const toml::node& node, const std::string& prefix) {
  const toml::table* t = nullptr;
  LENSLET_SIM_ASSIGN(t, c.table(node, prefix));
  LENSLET_SIM_CHECK(
      c.onlyKeys(*t, prefix, keys({"velocity_mm_s", "angular_velocity_deg_s", "oscillation"})));
  Motion motion;
  if (const toml::node* v = t->get("velocity_mm_s")) {
    LENSLET_SIM_ASSIGN(motion.velocity_mm_s, c.vec3(*v, joinKey(prefix, "velocity_mm_s"), false));
  }
  if (const toml::node* w = t->get("angular_velocity_deg_s")) {
    LENSLET_SIM_ASSIGN(motion.angular_velocity_deg_s,
                       c.vec3(*w, joinKey(prefix, "angular_velocity_deg_s"), false));
  }
  if (const toml::node* o = t->get("oscillation")) {
    const std::string oprefix = joinKey(prefix, "oscillation");
    const toml::table* ot = nullptr;
    LENSLET_SIM_ASSIGN(ot, c.table(*o, oprefix));
    LENSLET_SIM_CHECK(
        c.onlyKeys(*ot, oprefix, keys({"amplitude_mm", "frequency_hz", "phase_deg"})));
    const toml::node* amplitude = nullptr;
    LENSLET_SIM_ASSIGN(amplitude, c.require(*ot, oprefix, "amplitude_mm"));
    LENSLET_SIM_ASSIGN(motion.amplitude_mm,
                       c.vec3(*amplitude, joinKey(oprefix, "amplitude_mm"), false));
    const toml::node* frequency = nullptr;
    LENSLET_SIM_ASSIGN(frequency, c.require(*ot, oprefix, "frequency_hz"));
    LENSLET_SIM_ASSIGN(motion.frequency_hz,
                       c.positive(*frequency, joinKey(oprefix, "frequency_hz")));
    if (const toml::node* phase = ot->get("phase_deg")) {
      LENSLET_SIM_ASSIGN(motion.phase_deg, c.number(*phase, joinKey(oprefix, "phase_deg")));
    }
  }
  return motion;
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

Status parseShape(const Checker& c, const toml::table& t, const std::string& prefix,
                  std::string_view type, const toml::node& type_node, ShapeDesc& shape) {
  const std::vector<std::string_view> common = {"name", "type", "pose", "motion", "texture"};
  auto allow = [&](std::initializer_list<std::string_view> own) {
    std::vector<std::string_view> out = common;
    out.insert(out.end(), own);
    return out;
  };
  auto need = [&](std::string_view key, double& out, bool nonneg_only = false) -> Status {
    const toml::node* node = nullptr;
    LENSLET_SIM_ASSIGN(node, c.require(t, prefix, key));
    LENSLET_SIM_ASSIGN(out, nonneg_only ? c.nonNegative(*node, joinKey(prefix, key))
                                        : c.positive(*node, joinKey(prefix, key)));
    return Ok{};
  };
  auto segments = [&]() -> Status {
    if (const toml::node* node = t.get("segments")) {
      int64_t n = 0;
      LENSLET_SIM_ASSIGN(n,
                         c.integer(*node, joinKey(prefix, "segments"), kMinSegments, kMaxSegments));
      shape.segments = static_cast<int>(n);
    }
    return Ok{};
  };

  if (type == "plane") {
    shape.kind = ShapeKind::Plane;
    LENSLET_SIM_CHECK(c.onlyKeys(t, prefix, allow({"width_mm", "height_mm"})));
    LENSLET_SIM_CHECK(need("width_mm", shape.width_mm));
    LENSLET_SIM_CHECK(need("height_mm", shape.height_mm));
  } else if (type == "box") {
    shape.kind = ShapeKind::Box;
    LENSLET_SIM_CHECK(c.onlyKeys(t, prefix, allow({"size_mm"})));
    const toml::node* node = nullptr;
    LENSLET_SIM_ASSIGN(node, c.require(t, prefix, "size_mm"));
    LENSLET_SIM_ASSIGN(shape.size_mm, c.vec3(*node, joinKey(prefix, "size_mm"), true));
  } else if (type == "sphere") {
    shape.kind = ShapeKind::Sphere;
    LENSLET_SIM_CHECK(c.onlyKeys(t, prefix, allow({"radius_mm", "segments"})));
    LENSLET_SIM_CHECK(need("radius_mm", shape.radius_mm));
    LENSLET_SIM_CHECK(segments());
  } else if (type == "cylinder") {
    shape.kind = ShapeKind::Cylinder;
    LENSLET_SIM_CHECK(c.onlyKeys(t, prefix, allow({"radius_mm", "height_mm", "segments"})));
    LENSLET_SIM_CHECK(need("radius_mm", shape.radius_mm));
    LENSLET_SIM_CHECK(need("height_mm", shape.height_mm));
    LENSLET_SIM_CHECK(segments());
  } else if (type == "torus") {
    shape.kind = ShapeKind::Torus;
    LENSLET_SIM_CHECK(
        c.onlyKeys(t, prefix, allow({"major_radius_mm", "minor_radius_mm", "segments"})));
    LENSLET_SIM_CHECK(need("major_radius_mm", shape.major_radius_mm));
    LENSLET_SIM_CHECK(need("minor_radius_mm", shape.minor_radius_mm));
    if (!(shape.minor_radius_mm < shape.major_radius_mm)) {
      return c.at(*t.get("minor_radius_mm"), joinKey(prefix, "minor_radius_mm"),
                  fmt::format("must be smaller than major_radius_mm ({}), found {}",
                              shape.major_radius_mm, shape.minor_radius_mm));
    }
    LENSLET_SIM_CHECK(segments());
  } else if (type == "heightfield") {
    shape.kind = ShapeKind::Heightfield;
    LENSLET_SIM_CHECK(c.onlyKeys(
        t, prefix,
        allow({"width_mm", "depth_mm", "height_mm", "resolution", "height_image", "waves"})));
    LENSLET_SIM_CHECK(need("width_mm", shape.width_mm));
    LENSLET_SIM_CHECK(need("depth_mm", shape.depth_mm));
    LENSLET_SIM_CHECK(need("height_mm", shape.height_mm, true));
    if (const toml::node* node = t.get("resolution")) {
      const std::string key = joinKey(prefix, "resolution");
      const toml::array* a = nullptr;
      LENSLET_SIM_ASSIGN(a, c.array(*node, key, 2, "2 integers (nx, nz)"));
      int64_t nx = 0, nz = 0;
      LENSLET_SIM_ASSIGN(nx, c.integer(*a->get(0), key + "[0]", 1, kMaxGrid));
      LENSLET_SIM_ASSIGN(nz, c.integer(*a->get(1), key + "[1]", 1, kMaxGrid));
      shape.grid_x = static_cast<int>(nx);
      shape.grid_z = static_cast<int>(nz);
    }
    const toml::node* image = t.get("height_image");
    const toml::node* waves = t.get("waves");
    if ((image == nullptr) == (waves == nullptr)) {
      return Error::configuration(
          fmt::format("{}:{}: object '{}' needs exactly one of '{}' and '{}'", c.source(),
                      t.source().begin.line, prefix, joinKey(prefix, "height_image"),
                      joinKey(prefix, "waves")));
    }
    if (image != nullptr) {
      const std::string key = joinKey(prefix, "height_image");
      LENSLET_SIM_ASSIGN(shape.file, c.existingFile(*image, key, "height image"));
      Result<cv::Mat> raw = readImageFile(shape.file, "height image");
      if (raw) {
        raw = toGrey(std::move(raw).value(), shape.file);
      }
      if (!raw) {
        return c.at(*image, key,
                    fmt::format("names an image that cannot be used: {}", raw.error().message));
      }
      cv::Mat heights;
      raw->convertTo(heights, CV_32F, raw->depth() == CV_16U ? 1.0 / 65535.0 : 1.0 / 255.0);
      shape.height_map = std::make_shared<const cv::Mat>(std::move(heights));
    } else {
      const std::string wprefix = joinKey(prefix, "waves");
      const toml::table* wt = nullptr;
      LENSLET_SIM_ASSIGN(wt, c.table(*waves, wprefix));
      LENSLET_SIM_CHECK(c.onlyKeys(*wt, wprefix, keys({"wavelength_mm"})));
      const toml::node* wl = nullptr;
      LENSLET_SIM_ASSIGN(wl, c.require(*wt, wprefix, "wavelength_mm"));
      const std::string key = joinKey(wprefix, "wavelength_mm");
      const toml::array* a = nullptr;
      LENSLET_SIM_ASSIGN(a, c.array(*wl, key, 2, "2 numbers (lx, lz)"));
      LENSLET_SIM_ASSIGN(shape.wavelength_x_mm, c.positive(*a->get(0), key + "[0]"));
      LENSLET_SIM_ASSIGN(shape.wavelength_z_mm, c.positive(*a->get(1), key + "[1]"));
    }
  } else if (type == "mesh") {
    shape.kind = ShapeKind::Mesh;
    LENSLET_SIM_CHECK(c.onlyKeys(t, prefix, allow({"file", "scale", "recenter"})));
    const toml::node* file = nullptr;
    LENSLET_SIM_ASSIGN(file, c.require(t, prefix, "file"));
    const std::string key = joinKey(prefix, "file");
    LENSLET_SIM_ASSIGN(shape.file, c.existingFile(*file, key, "mesh"));
    double scale = 1.0;
    if (const toml::node* node = t.get("scale")) {
      LENSLET_SIM_ASSIGN(scale, c.positive(*node, joinKey(prefix, "scale")));
    }
    bool recenter = true;
    if (const toml::node* node = t.get("recenter")) {
      LENSLET_SIM_ASSIGN(recenter, c.boolean(*node, joinKey(prefix, "recenter")));
    }
    Result<MeshData> mesh = loadMeshFile(shape.file);
    if (!mesh) {
      return c.at(*file, key,
                  fmt::format("names a mesh that cannot be read: {}", mesh.error().message));
    }
    shape.mesh = std::make_shared<const MeshData>(prepareMesh(std::move(*mesh), scale, recenter));
  } else {
    return c.at(type_node, joinKey(prefix, "type"),
                fmt::format("must be one of plane, box, sphere, cylinder, torus, heightfield, "
                            "mesh; found \"{}\"",
                            type));
  }
  return Ok{};
}

Result<ObjectDesc> parseObject(const Checker& c, const toml::node& node, size_t index) {
  const std::string prefix = fmt::format("object[{}]", index);
  const toml::table* t = nullptr;
  LENSLET_SIM_ASSIGN(t, c.table(node, prefix));
  ObjectDesc object;
  object.source_line = static_cast<int>(t->source().begin.line);
  object.name = fmt::format("object{}", index);
  if (const toml::node* name = t->get("name")) {
    LENSLET_SIM_ASSIGN(object.name, c.string(*name, joinKey(prefix, "name")));
    if (object.name.empty()) {
      return c.at(*name, joinKey(prefix, "name"), "must not be empty");
    }
    if (object.name == "background") {
      return c.at(*name, joinKey(prefix, "name"),
                  "is \"background\", which is reserved for the [background] wall");
    }
  }
  const toml::node* type_node = nullptr;
  LENSLET_SIM_ASSIGN(type_node, c.require(*t, prefix, "type"));
  std::string type;
  LENSLET_SIM_ASSIGN(type, c.string(*type_node, joinKey(prefix, "type")));
  LENSLET_SIM_CHECK(parseShape(c, *t, prefix, type, *type_node, object.shape));

  const toml::node* pose = nullptr;
  LENSLET_SIM_ASSIGN(pose, c.require(*t, prefix, "pose"));
  LENSLET_SIM_ASSIGN(object.pose, parsePose(c, *pose, joinKey(prefix, "pose")));
  if (const toml::node* motion = t->get("motion")) {
    LENSLET_SIM_ASSIGN(object.motion, parseMotion(c, *motion, joinKey(prefix, "motion")));
  }
  if (const toml::node* texture = t->get("texture")) {
    LENSLET_SIM_ASSIGN(object.texture, parseTexture(c, *texture, joinKey(prefix, "texture"),
                                                    object.shape.mesh.get()));
  } else if (object.shape.mesh && !object.shape.mesh->bgr.empty()) {
    object.texture.kind = TextureKind::VertexColor;
  }
  return object;
}

Result<ObjectDesc> parseBackground(const Checker& c, const toml::node& node) {
  const std::string prefix = "background";
  const toml::table* t = nullptr;
  LENSLET_SIM_ASSIGN(t, c.table(node, prefix));
  LENSLET_SIM_CHECK(
      c.onlyKeys(*t, prefix, keys({"distance_mm", "width_mm", "height_mm", "texture"})));
  ObjectDesc wall;
  wall.name = "background";
  wall.background = true;
  wall.source_line = static_cast<int>(t->source().begin.line);
  wall.shape.kind = ShapeKind::Plane;
  const toml::node* distance = nullptr;
  LENSLET_SIM_ASSIGN(distance, c.require(*t, prefix, "distance_mm"));
  double z = 0;
  LENSLET_SIM_ASSIGN(z, c.positive(*distance, "background.distance_mm"));
  wall.pose.position_mm = {0, 0, z};
  wall.shape.width_mm = 2.4 * z;
  wall.shape.height_mm = 1.8 * z;
  if (const toml::node* w = t->get("width_mm")) {
    LENSLET_SIM_ASSIGN(wall.shape.width_mm, c.positive(*w, "background.width_mm"));
  }
  if (const toml::node* h = t->get("height_mm")) {
    LENSLET_SIM_ASSIGN(wall.shape.height_mm, c.positive(*h, "background.height_mm"));
  }
  if (const toml::node* texture = t->get("texture")) {
    LENSLET_SIM_ASSIGN(wall.texture, parseTexture(c, *texture, "background.texture", nullptr));
  } else {
    wall.texture.kind = TextureKind::Noise;
    wall.texture.colors_bgr = {cv::Vec3b(150, 150, 150), cv::Vec3b(90, 90, 90)};
    wall.texture.width_px = wall.texture.height_px = 1024;
    wall.texture.feature_size = 0.02;
  }
  return wall;
}

}  // namespace

Result<SceneDescription> parseScene(std::string_view text, const std::string& source_name,
                                    const fs::path& base_dir) {
  auto document = parseTomlDocument(text, source_name);
  if (!document) {
    return document.error();
  }
  const toml::table root = std::move(document).value();

  const Checker c(source_name, base_dir);
  LENSLET_SIM_CHECK(
      c.onlyKeys(root, "", keys({"name", "description", "subject", "background", "object"})));
  SceneDescription scene;
  scene.source = source_name;
  if (const toml::node* name = root.get("name")) {
    LENSLET_SIM_ASSIGN(scene.name, c.string(*name, "name"));
  }
  if (const toml::node* description = root.get("description")) {
    LENSLET_SIM_ASSIGN(scene.description, c.string(*description, "description"));
  }

  const toml::node* objects = root.get("object");
  if (objects == nullptr) {
    return Error::configuration(
        fmt::format("{}: the scene has no objects (add at least one [[object]])", source_name));
  }
  const toml::array* list = objects->as_array();
  if (list == nullptr || !list->is_array_of_tables() || list->empty()) {
    return c.at(*objects, "object",
                fmt::format("must be an array of tables ([[object]] sections), found {}",
                            typeName(*objects)));
  }
  for (size_t k = 0; k < list->size(); ++k) {
    ObjectDesc object;
    LENSLET_SIM_ASSIGN(object, parseObject(c, *list->get(k), k));
    if (scene.find(object.name) >= 0) {
      return Error::configuration(
          fmt::format("{}:{}: key 'object[{}].name': \"{}\" is already used by another "
                      "object",
                      source_name, object.source_line, k, object.name));
    }
    scene.objects.push_back(std::move(object));
  }
  if (const toml::node* background = root.get("background")) {
    ObjectDesc wall;
    LENSLET_SIM_ASSIGN(wall, parseBackground(c, *background));
    scene.objects.push_back(std::move(wall));
  }

  if (const toml::node* subject = root.get("subject")) {
    const toml::array* names = nullptr;
    LENSLET_SIM_ASSIGN(names, c.array(*subject, "subject", 0, "object names"));
    if (names->empty()) {
      return c.at(*subject, "subject", "must name at least one object");
    }
    for (size_t k = 0; k < names->size(); ++k) {
      const std::string key = fmt::format("subject[{}]", k);
      std::string name;
      LENSLET_SIM_ASSIGN(name, c.string(*names->get(k), key));
      const int index = scene.find(name);
      if (index < 0) {
        return c.at(*names->get(k), key, fmt::format("names \"{}\", which is not an object", name));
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
  return scene;
}

Result<SceneDescription> loadSceneFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    return Error::configuration(
        fmt::format("scene file '{}' does not exist or is not a file", path.string()));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Error::configuration(
        fmt::format("cannot open scene file '{}': {}", path.string(), std::strerror(errno)));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    return Error::configuration(fmt::format("cannot read scene file '{}'", path.string()));
  }
  return parseScene(text.str(), path.string(), path.parent_path());
}

}  // namespace lenslet::sim

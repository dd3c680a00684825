#include "pipeline/camera/camera_file.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "pipeline/core/strict_toml.h"
#include "pipeline/core/text_file.h"
#include "pipeline/core/toml_names.h"

namespace lenslet {

namespace {

constexpr double kRotationTolerance = 1e-3;
constexpr int kMaxImageSide = 65535;  // beyond any real sensor; keeps int arithmetic safe
constexpr double kAny = std::numeric_limits<double>::infinity();

void readIntrinsics(TomlReader& t, Intrinsics& in) {
  for (const char* key : {"width", "height", "fx", "fy", "cx", "cy"}) {
    t.need(key);
  }
  t.get("width", in.width, 1, kMaxImageSide, "px");
  t.get("height", in.height, 1, kMaxImageSide, "px");
  t.getPositive("fx", in.fx, kAny, "px");
  t.getPositive("fy", in.fy, kAny, "px");
  t.get("cx", in.cx, -kAny, kAny, "px");
  t.get("cy", in.cy, -kAny, kAny, "px");
  std::vector<double> k;
  if (t.get("distortion", k, 4, 5, -kAny, kAny, "k1 k2 p1 p2 k3; k3 = 0 when 4")) {
    std::copy(k.begin(), k.end(), in.distortion.begin());  // missing k3 stays 0
  }
}

void readExtrinsics(TomlReader& t, CameraModel& model) {
  std::array<double, 9> rotation{};
  if (t.get("rotation", rotation, -kAny, kAny, "row-major 3x3")) {
    std::copy(rotation.begin(), rotation.end(), std::begin(model.rotation.m));
    const Mat3& m = model.rotation;
    // R R^T = I catches scaled or sheared matrices; det = +1 catches mirrors.
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const double rrt = m.m[3 * i] * m.m[3 * j] + m.m[3 * i + 1] * m.m[3 * j + 1] +
                           m.m[3 * i + 2] * m.m[3 * j + 2];
        const double deviation = std::abs(rrt - (i == j ? 1.0 : 0.0));
        if (deviation > kRotationTolerance) {
          // Rows and columns count from 1, like every index in a message.
          return t.fail("rotation",
                        fmt::format("is not orthonormal: (R R^T)[{}][{}] = {}, "
                                    "expected {} (tolerance {})",
                                    i + 1, j + 1, rrt, i == j ? 1 : 0, kRotationTolerance));
        }
      }
    }
    const double det = m.m[0] * (m.m[4] * m.m[8] - m.m[5] * m.m[7]) -
                       m.m[1] * (m.m[3] * m.m[8] - m.m[5] * m.m[6]) +
                       m.m[2] * (m.m[3] * m.m[7] - m.m[4] * m.m[6]);
    if (det < 0) {
      return t.fail("rotation",
                    fmt::format("is a reflection (determinant {}), not a rotation", det));
    }
  }
  std::array<double, 3> translation{};
  if (t.get("translation_mm", translation, -kAny, kAny, "x y z in mm")) {
    model.translation_mm = {translation[0], translation[1], translation[2]};
  }
}

}  // namespace

Result<CameraModel> parseCameraFile(std::string_view text, const std::string& source_name) {
  auto document = parseTomlDocument(text, source_name);
  if (!document) {
    return document.error();
  }
  const toml::table root_table = std::move(document).value();

  TomlReader root(&root_table, source_name);
  std::string description;
  root.get("description", description);
  TomlReader depth = root.table("depth");
  TomlReader color = root.table("color");
  TomlReader extrinsics = root.table("depth_to_color");
  // Unknown tables first: a misspelt [colour] would otherwise read as a missing [color].
  [[maybe_unused]] Status status = root.finish();
  CameraModel model;
  for (auto [name, reader, intrinsics] :
       {std::tuple{"depth", &depth, &model.depth}, std::tuple{"color", &color, &model.color}}) {
    if (root.require(name, fmt::format("a camera file needs a [{}] table", name))) {
      readIntrinsics(*reader, *intrinsics);
      status = reader->finish();
    }
  }
  readExtrinsics(extrinsics, model);
  if (Status s = extrinsics.finish(); !s) {
    return s.error();
  }
  return model;
}

Result<CameraModel> loadCameraFile(const std::filesystem::path& path) {
  Result<std::string> text = readTextFile(path, "camera file");
  if (!text) {
    return text.error();
  }
  return parseCameraFile(*text, path.string());
}

namespace {

// fmt's "{}" is the shortest text that parses back to the same double; TOML
// reads it as a float, or as an integer when it has no point (both accepted).
std::string numberList(const double* values, size_t count) {
  std::string out = "[";
  for (size_t i = 0; i < count; ++i) {
    out += fmt::format("{}{}", i == 0 ? "" : ", ", values[i]);
  }
  return out + "]";
}

std::string intrinsicsTable(std::string_view name, const Intrinsics& in) {
  return fmt::format(
      "[{}]\nwidth = {}\nheight = {}\nfx = {}\nfy = {}\ncx = {}\ncy = {}\ndistortion = {}\n", name,
      in.width, in.height, in.fx, in.fy, in.cx, in.cy,
      numberList(in.distortion.data(), in.distortion.size()));
}

}  // namespace

std::string formatCameraFile(const CameraModel& model, const std::string& description) {
  std::string out;
  if (!description.empty()) {
    std::ostringstream quoted;
    quoted << toml::value<std::string>(description);  // toml++ escapes it
    out += "description = " + quoted.str() + "\n\n";
  }
  out += intrinsicsTable("depth", model.depth) + "\n" + intrinsicsTable("color", model.color);
  const double translation[3] = {model.translation_mm.x, model.translation_mm.y,
                                 model.translation_mm.z};
  out += fmt::format("\n[depth_to_color]\nrotation = {}\ntranslation_mm = {}\n",
                     numberList(model.rotation.m, 9), numberList(translation, 3));
  return out;
}

Status writeCameraFile(const std::filesystem::path& path, const CameraModel& model,
                       const std::string& description) {
  const std::string text = formatCameraFile(model, description);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return Error::configuration(
        fmt::format("cannot create camera file '{}': {}", path.string(), std::strerror(errno)));
  }
  out << text;
  out.close();
  if (!out) {
    return Error::configuration(fmt::format("cannot write camera file '{}'", path.string()));
  }
  return Ok{};
}

}  // namespace lenslet

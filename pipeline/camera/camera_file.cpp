#include "pipeline/camera/camera_file.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "pipeline/core/toml_names.h"

namespace lenslet {

namespace {

constexpr double kRotationTolerance = 1e-3;
constexpr int64_t kMaxImageSide = 65535;  // beyond any real sensor; keeps int arithmetic safe

std::string_view typeName(toml::node_type type) {
  return tomlTypeName(type);
}

std::string joinKey(std::string_view prefix, std::string_view key) {
  return joinTomlKey(prefix, key);
}

// Everything a message needs to say where it is.
class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}

  Error at(const toml::node& node, std::string_view key, std::string_view problem) const {
    return Error::configuration(
        fmt::format("{}:{}: key '{}' {}", source_, node.source().begin.line, key, problem));
  }

  // Refuses keys not in `allowed` (typos would otherwise silently keep defaults).
  Status onlyKeys(const toml::table& table, std::string_view prefix,
                  std::initializer_list<std::string_view> allowed) const {
    for (auto&& [key, node] : table) {
      bool known = false;
      for (std::string_view a : allowed) {
        known = known || key.str() == a;
      }
      if (!known) {
        std::string list;
        for (std::string_view a : allowed) {
          list += list.empty() ? "" : ", ";
          list += a;
        }
        return Error::configuration(fmt::format(
            "{}:{}: unknown {} '{}' (allowed here: {})", source_, key.source().begin.line,
            node.is_table() ? "table" : "key", joinKey(prefix, key.str()), list));
      }
    }
    return Ok{};
  }

  Result<const toml::node*> require(const toml::table& table, std::string_view table_name,
                                    std::string_view key) const {
    if (const toml::node* node = table.get(key)) {
      return node;
    }
    if (table_name.empty()) {
      return Error::configuration(fmt::format("{}: missing required table [{}]", source_, key));
    }
    return Error::configuration(fmt::format("{}:{}: missing required key '{}' in table [{}]",
                                            source_, table.source().begin.line,
                                            joinKey(table_name, key), table_name));
  }

  Result<const toml::table*> asTable(const toml::node& node, std::string_view key) const {
    if (const toml::table* table = node.as_table()) {
      return table;
    }
    return at(node, key, fmt::format("must be a table, found {}", typeName(node.type())));
  }

  Result<double> number(const toml::node& node, std::string_view key) const {
    double value = 0;
    if (const auto* i = node.as_integer()) {
      value = static_cast<double>(i->get());
    } else if (const auto* f = node.as_floating_point()) {
      value = f->get();
    } else {
      return at(node, key, fmt::format("must be a number, found {}", typeName(node.type())));
    }
    if (!std::isfinite(value)) {
      return at(node, key, fmt::format("must be finite, found {}", value));
    }
    return value;
  }

  Result<double> positiveNumber(const toml::node& node, std::string_view key) const {
    Result<double> value = number(node, key);
    if (value.ok() && !(*value > 0.0)) {
      return at(node, key, fmt::format("must be > 0, found {}", *value));
    }
    return value;
  }

  Result<int> imageSide(const toml::node& node, std::string_view key) const {
    const auto* i = node.as_integer();
    if (i == nullptr) {
      return at(node, key, fmt::format("must be an integer, found {}", typeName(node.type())));
    }
    const int64_t value = i->get();
    if (value < 1 || value > kMaxImageSide) {
      return at(node, key, fmt::format("must be between 1 and {}, found {}", kMaxImageSide, value));
    }
    return static_cast<int>(value);
  }

  // An array of numbers whose length is one of `lengths`.
  Result<std::vector<double>> numbers(const toml::node& node, std::string_view key,
                                      std::initializer_list<size_t> lengths,
                                      std::string_view expected) const {
    const toml::array* array = node.as_array();
    if (array == nullptr) {
      return at(node, key,
                fmt::format("must be an array of {}, found {}", expected, typeName(node.type())));
    }
    bool length_ok = false;
    for (size_t n : lengths) {
      length_ok = length_ok || array->size() == n;
    }
    if (!length_ok) {
      return at(
          node, key,
          fmt::format("must be an array of {}, found {} element(s)", expected, array->size()));
    }
    std::vector<double> values;
    size_t index = 0;
    for (const toml::node& element : *array) {
      Result<double> value = number(element, fmt::format("{}[{}]", key, index++));
      if (!value) {
        return value.error();
      }
      values.push_back(*value);
    }
    return values;
  }

 private:
  const std::string& source_;
};

Result<Intrinsics> parseIntrinsics(const Checker& check, const toml::table& table,
                                   std::string_view name) {
  if (Status s =
          check.onlyKeys(table, name, {"width", "height", "fx", "fy", "cx", "cy", "distortion"});
      !s) {
    return s.error();
  }
  Intrinsics in;
  for (auto [key, side] : {std::pair{"width", &in.width}, std::pair{"height", &in.height}}) {
    Result<const toml::node*> node = check.require(table, name, key);
    if (!node) {
      return node.error();
    }
    Result<int> value = check.imageSide(**node, joinKey(name, key));
    if (!value) {
      return value.error();
    }
    *side = *value;
  }
  for (auto [key, field, positive] :
       {std::tuple{"fx", &in.fx, true}, std::tuple{"fy", &in.fy, true},
        std::tuple{"cx", &in.cx, false}, std::tuple{"cy", &in.cy, false}}) {
    Result<const toml::node*> node = check.require(table, name, key);
    if (!node) {
      return node.error();
    }
    const std::string full = joinKey(name, key);
    Result<double> value =
        positive ? check.positiveNumber(**node, full) : check.number(**node, full);
    if (!value) {
      return value.error();
    }
    *field = *value;
  }
  if (const toml::node* node = table.get("distortion")) {
    Result<std::vector<double>> k = check.numbers(*node, joinKey(name, "distortion"), {4, 5},
                                                  "5 numbers (k1 k2 p1 p2 k3) or 4 (k3 = 0)");
    if (!k) {
      return k.error();
    }
    std::copy(k->begin(), k->end(), in.distortion.begin());  // missing k3 stays 0
  }
  return in;
}

Status parseExtrinsics(const Checker& check, const toml::table& table, CameraModel& model) {
  constexpr std::string_view kName = "depth_to_color";
  if (Status s = check.onlyKeys(table, kName, {"rotation", "translation_mm"}); !s) {
    return s;
  }
  if (const toml::node* node = table.get("rotation")) {
    const std::string key = joinKey(kName, "rotation");
    Result<std::vector<double>> r = check.numbers(*node, key, {9}, "9 numbers (row-major 3x3)");
    if (!r) {
      return r.error();
    }
    std::copy(r->begin(), r->end(), std::begin(model.rotation.m));
    const Mat3& m = model.rotation;
    // R R^T = I catches scaled or sheared matrices; det = +1 catches mirrors.
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const double rrt = m.m[3 * i] * m.m[3 * j] + m.m[3 * i + 1] * m.m[3 * j + 1] +
                           m.m[3 * i + 2] * m.m[3 * j + 2];
        const double deviation = std::abs(rrt - (i == j ? 1.0 : 0.0));
        if (deviation > kRotationTolerance) {
          return check.at(*node, key,
                          fmt::format("is not orthonormal: (R R^T)[{}][{}] = {}, expected {} "
                                      "(tolerance {})",
                                      i, j, rrt, i == j ? 1 : 0, kRotationTolerance));
        }
      }
    }
    const double det = m.m[0] * (m.m[4] * m.m[8] - m.m[5] * m.m[7]) -
                       m.m[1] * (m.m[3] * m.m[8] - m.m[5] * m.m[6]) +
                       m.m[2] * (m.m[3] * m.m[7] - m.m[4] * m.m[6]);
    if (det < 0) {
      return check.at(*node, key,
                      fmt::format("is a reflection (determinant {}), not a rotation", det));
    }
  }
  if (const toml::node* node = table.get("translation_mm")) {
    Result<std::vector<double>> t =
        check.numbers(*node, joinKey(kName, "translation_mm"), {3}, "3 numbers (x y z in mm)");
    if (!t) {
      return t.error();
    }
    model.translation_mm = {(*t)[0], (*t)[1], (*t)[2]};
  }
  return Ok{};
}

}  // namespace

Result<CameraModel> parseCameraFile(std::string_view text, const std::string& source_name) {
  auto document = parseTomlDocument(text, source_name);
  if (!document) {
    return document.error();
  }
  const toml::table root = std::move(document).value();

  const Checker check(source_name);
  if (Status s = check.onlyKeys(root, "", {"description", "depth", "color", "depth_to_color"});
      !s) {
    return s.error();
  }
  if (const toml::node* node = root.get("description"); node != nullptr && !node->is_string()) {
    return check.at(*node, "description",
                    fmt::format("must be a string, found {}", typeName(node->type())));
  }

  CameraModel model;
  for (auto [name, intrinsics] :
       {std::pair{"depth", &model.depth}, std::pair{"color", &model.color}}) {
    Result<const toml::node*> node = check.require(root, "", name);
    if (!node) {
      return node.error();
    }
    Result<const toml::table*> table = check.asTable(**node, name);
    if (!table) {
      return table.error();
    }
    Result<Intrinsics> parsed = parseIntrinsics(check, **table, name);
    if (!parsed) {
      return parsed.error();
    }
    *intrinsics = *parsed;
  }
  if (const toml::node* node = root.get("depth_to_color")) {
    Result<const toml::table*> table = check.asTable(*node, "depth_to_color");
    if (!table) {
      return table.error();
    }
    if (Status s = parseExtrinsics(check, **table, model); !s) {
      return s.error();
    }
  }
  return model;
}

Result<CameraModel> loadCameraFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return Error::configuration(fmt::format("camera file '{}' does not exist", path.string()));
  }
  if (std::filesystem::is_directory(path, ec)) {
    return Error::configuration(
        fmt::format("camera file '{}' is a directory, not a file", path.string()));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Error::configuration(
        fmt::format("cannot open camera file '{}': {}", path.string(), std::strerror(errno)));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    return Error::configuration(fmt::format("cannot read camera file '{}'", path.string()));
  }
  return parseCameraFile(text.str(), path.string());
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

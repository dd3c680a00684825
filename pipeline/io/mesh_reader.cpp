#include "pipeline/io/mesh_reader.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <unordered_map>

#include <fmt/format.h>

#include "pipeline/core/text_file.h"

namespace lenslet {

namespace {

// ---------------------------------------------------------------- helpers

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  size_t k = 0;
  while (k < line.size()) {
    while (k < line.size() && std::isspace(static_cast<unsigned char>(line[k])) != 0) {
      ++k;
    }
    const size_t begin = k;
    while (k < line.size() && std::isspace(static_cast<unsigned char>(line[k])) == 0) {
      ++k;
    }
    if (k > begin) {
      words.push_back(line.substr(begin, k - begin));
    }
  }
  return words;
}

std::optional<double> toDouble(std::string_view word) {
  double value = 0;
  const char* end = word.data() + word.size();
  auto [ptr, ec] = std::from_chars(word.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

std::optional<int64_t> toInteger(std::string_view word) {
  int64_t value = 0;
  const char* end = word.data() + word.size();
  auto [ptr, ec] = std::from_chars(word.data(), end, value);
  if (ec != std::errc() || ptr != end) {
    return std::nullopt;
  }
  return value;
}

uint8_t colorByte(double value, bool unit_range) {
  const double v = unit_range ? value * 255.0 : value;
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
}

// Checks what both readers promise: indices in range, finite positions. A
// mesh without faces is a valid file (the tool exports one for an empty
// frame); whoever needs a surface refuses it.
Status validate(const MeshData& mesh, const std::string& source) {
  const size_t n = mesh.vertexCount();
  for (size_t k = 0; k < mesh.triangles.size(); ++k) {
    if (mesh.triangles[k] >= n) {
      return Error::configuration(
          fmt::format("{}: face {} uses vertex {}, but there are only {} vertices", source, k / 3,
                      mesh.triangles[k], n));
    }
  }
  for (size_t k = 0; k < mesh.xyz.size(); ++k) {
    if (!std::isfinite(mesh.xyz[k])) {
      return Error::configuration(
          fmt::format("{}: vertex {} has a non-finite coordinate", source, k / 3));
    }
  }
  // A double beyond float's range becomes infinite as a float.
  for (size_t k = 0; k < mesh.uv.size(); ++k) {
    if (!std::isfinite(mesh.uv[k])) {
      return Error::configuration(
          fmt::format("{}: vertex {} has a non-finite texture coordinate", source, k / 2));
    }
  }
  return Ok{};
}

// ---------------------------------------------------------------- PLY

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<PlyType> plyType(std::string_view name) {
  static const std::pair<std::string_view, PlyType> kTypes[] = {
      {"char", PlyType::Int8},       {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
      {"uint8", PlyType::UInt8},     {"short", PlyType::Int16},     {"int16", PlyType::Int16},
      {"ushort", PlyType::UInt16},   {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
      {"int32", PlyType::Int32},     {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
      {"float", PlyType::Float32},   {"float32", PlyType::Float32}, {"double", PlyType::Float64},
      {"float64", PlyType::Float64},
  };
  for (const auto& [key, type] : kTypes) {
    if (key == name) {
      return type;
    }
  }
  return std::nullopt;
}

size_t plySize(PlyType type) {
  switch (type) {
    case PlyType::Int8:
    case PlyType::UInt8:
      return 1;
    case PlyType::Int16:
    case PlyType::UInt16:
      return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 1;
}

bool isFloatType(PlyType type) {
  return type == PlyType::Float32 || type == PlyType::Float64;
}

// The largest value of an integer type (list lengths are integers).
double plyMax(PlyType type) {
  switch (type) {
    case PlyType::Int8:
      return std::numeric_limits<int8_t>::max();
    case PlyType::UInt8:
      return std::numeric_limits<uint8_t>::max();
    case PlyType::Int16:
      return std::numeric_limits<int16_t>::max();
    case PlyType::UInt16:
      return std::numeric_limits<uint16_t>::max();
    case PlyType::Int32:
      return std::numeric_limits<int32_t>::max();
    case PlyType::UInt32:
      return std::numeric_limits<uint32_t>::max();
    case PlyType::Float32:
    case PlyType::Float64:
      break;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;
  bool is_list = false;
  PlyType count_type = PlyType::UInt8;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

// Reads scalars from the body, in ascii or little-endian binary.
class PlyBody {
 public:
  PlyBody(std::string_view bytes, bool ascii) : bytes_(bytes), ascii_(ascii) {}

  size_t remaining() const { return bytes_.size() - pos_; }

  // The most records of an element that the rest of the body can hold. A
  // record needs at least one value per property (an empty list still has
  // its length): in binary the sizes of those values, in ascii one character
  // and one separator each.
  size_t maxRecords(const std::vector<PlyProperty>& properties) const {
    size_t record = 0;
    for (const PlyProperty& p : properties) {
      record += ascii_ ? 2 : plySize(p.is_list ? p.count_type : p.type);
    }
    // In ascii the last value of the file needs no separator after it.
    const size_t bytes = ascii_ ? remaining() + 1 : remaining();
    return record == 0 ? std::numeric_limits<size_t>::max() : bytes / record;
  }

  std::optional<double> read(PlyType type) {
    if (ascii_) {
      while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_])) != 0) {
        pos_ += 1;
      }
      const size_t begin = pos_;
      while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_])) == 0) {
        pos_ += 1;
      }
      if (pos_ == begin) {
        return std::nullopt;
      }
      return toDouble(bytes_.substr(begin, pos_ - begin));
    }
    const size_t size = plySize(type);
    if (pos_ + size > bytes_.size()) {
      return std::nullopt;
    }
    const char* p = bytes_.data() + pos_;
    pos_ += size;
    // Little-endian hosts only (x86-64 and AArch64 Linux): memcpy is the decode.
    switch (type) {
      case PlyType::Int8: {
        int8_t v;
        std::memcpy(&v, p, 1);
        return v;
      }
      case PlyType::UInt8: {
        uint8_t v;
        std::memcpy(&v, p, 1);
        return v;
      }
      case PlyType::Int16: {
        int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case PlyType::UInt16: {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case PlyType::Int32: {
        int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::UInt32: {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::Float32: {
        float v;
        std::memcpy(&v, p, 4);
        return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
      }
      case PlyType::Float64: {
        double v;
        std::memcpy(&v, p, 8);
        return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
      }
    }
    return std::nullopt;
  }

 private:
  std::string_view bytes_;
  bool ascii_;
  size_t pos_ = 0;
};

int findProperty(const PlyElement& e, std::initializer_list<std::string_view> names) {
  for (std::string_view name : names) {
    for (size_t k = 0; k < e.properties.size(); ++k) {
      if (e.properties[k].name == name && !e.properties[k].is_list) {
        return static_cast<int>(k);
      }
    }
  }
  return -1;
}

}  // namespace

Result<MeshData> parsePly(std::string_view bytes, const std::string& source) {
  // Header: lines up to and including "end_header".
  size_t pos = 0;
  int line_number = 0;
  auto nextLine = [&]() -> std::optional<std::string_view> {
    if (pos >= bytes.size()) {
      return std::nullopt;
    }
    size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) {
      end = bytes.size();
    }
    std::string_view line = bytes.substr(pos, end - pos);
    pos = std::min(bytes.size(), end + 1);
    ++line_number;
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
    }
    return line;
  };

  auto first = nextLine();
  if (!first || *first != "ply") {
    return Error::configuration(
        fmt::format("{}:1: not a PLY file (the first line must be 'ply')", source));
  }
  bool ascii = false;
  bool have_format = false;
  bool ended = false;
  std::vector<PlyElement> elements;
  while (auto line = nextLine()) {
    const auto words = splitWords(*line);
    if (words.empty() || words[0] == "comment" || words[0] == "obj_info") {
      continue;
    }
    if (words[0] == "end_header") {
      ended = true;
      break;
    }
    if (words[0] == "format") {
      if (words.size() != 3) {
        return Error::configuration(
            fmt::format("{}:{}: malformed format line", source, line_number));
      }
      if (words[1] == "ascii") {
        ascii = true;
      } else if (words[1] == "binary_little_endian") {
        ascii = false;
      } else {
        return Error::configuration(fmt::format(
            "{}:{}: PLY format '{}' is not supported (use ascii or binary_little_endian)", source,
            line_number, words[1]));
      }
      have_format = true;
      continue;
    }
    if (words[0] == "element") {
      const auto count = words.size() == 3 ? toInteger(words[2]) : std::nullopt;
      if (!count || *count < 0) {
        return Error::configuration(
            fmt::format("{}:{}: malformed element line", source, line_number));
      }
      elements.push_back(PlyElement{std::string(words[1]), static_cast<size_t>(*count), {}});
      continue;
    }
    if (words[0] == "property") {
      if (elements.empty()) {
        return Error::configuration(
            fmt::format("{}:{}: property before any element", source, line_number));
      }
      PlyProperty prop;
      if (words.size() == 5 && words[1] == "list") {
        const auto count_type = plyType(words[2]);
        const auto item_type = plyType(words[3]);
        if (!count_type || !item_type || isFloatType(*count_type)) {
          return Error::configuration(
              fmt::format("{}:{}: bad list property types", source, line_number));
        }
        prop.is_list = true;
        prop.count_type = *count_type;
        prop.type = *item_type;
        prop.name = std::string(words[4]);
      } else if (words.size() == 3) {
        const auto type = plyType(words[1]);
        if (!type) {
          return Error::configuration(
              fmt::format("{}:{}: unknown property type '{}'", source, line_number, words[1]));
        }
        prop.type = *type;
        prop.name = std::string(words[2]);
      } else {
        return Error::configuration(
            fmt::format("{}:{}: malformed property line", source, line_number));
      }
      elements.back().properties.push_back(prop);
      continue;
    }
    return Error::configuration(
        fmt::format("{}:{}: unexpected header line '{}'", source, line_number, *line));
  }
  if (!ended) {
    return Error::configuration(fmt::format("{}: PLY header has no end_header", source));
  }
  if (!have_format) {
    return Error::configuration(fmt::format("{}: PLY header has no format line", source));
  }

  MeshData mesh;
  bool have_vertices = false, have_faces = false;
  PlyBody body(bytes.substr(pos), ascii);
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, iu = -1, iv = -1, ir = -1, ig = -1, ib = -1, iface = -1;
    if (is_vertex) {
      if (have_vertices) {
        return Error::configuration(fmt::format("{}: more than one vertex element", source));
      }
      have_vertices = true;
      ix = findProperty(e, {"x"});
      iy = findProperty(e, {"y"});
      iz = findProperty(e, {"z"});
      if (ix < 0 || iy < 0 || iz < 0) {
        return Error::configuration(
            fmt::format("{}: element vertex needs properties x, y and z", source));
      }
      iu = findProperty(e, {"u", "s", "texture_u", "texture_s"});
      iv = findProperty(e, {"v", "t", "texture_v", "texture_t"});
      if ((iu < 0) != (iv < 0)) {
        iu = iv = -1;
      }
      ir = findProperty(e, {"red", "diffuse_red"});
      ig = findProperty(e, {"green", "diffuse_green"});
      ib = findProperty(e, {"blue", "diffuse_blue"});
      if (ir < 0 || ig < 0 || ib < 0) {
        ir = ig = ib = -1;
      }
    }
    if (is_face) {
      if (have_faces) {
        return Error::configuration(fmt::format("{}: more than one face element", source));
      }
      have_faces = true;
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
          iface = static_cast<int>(k);
        }
      }
      if (iface < 0) {
        return Error::configuration(
            fmt::format("{}: element face needs a list property vertex_indices", source));
      }
      if (isFloatType(e.properties[static_cast<size_t>(iface)].type)) {
        return Error::configuration(
            fmt::format("{}: face vertex indices must be integers", source));
      }
    }

    // Counts from the header are checked against the bytes that are there
    // before anything is allocated or looped over.
    if (e.properties.empty()) {
      continue;  // records of no values take no bytes
    }
    if (const size_t most = body.maxRecords(e.properties); e.count > most) {
      return Error::configuration(fmt::format(
          "{}: element {} declares {} records, but the {} bytes left in the file hold at most {}",
          source, e.name, e.count, body.remaining(), most));
    }
    if (is_vertex) {
      mesh.xyz.reserve(3 * e.count);
      if (iu >= 0) {
        mesh.uv.reserve(2 * e.count);
      }
      if (ir >= 0) {
        mesh.bgr.reserve(3 * e.count);
      }
    }

    std::vector<double> values(e.properties.size(), 0.0);
    std::vector<int64_t> corners;
    for (size_t item = 0; item < e.count; ++item) {
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (!p.is_list) {
          const auto value = body.read(p.type);
          if (!value) {
            return Error::configuration(
                fmt::format("{}: {} {}: property '{}' is missing or not a finite number", source,
                            e.name, item, p.name));
          }
          values[k] = *value;
          continue;
        }
        const auto count = body.read(p.count_type);
        // (An ascii file may write any number where an integer belongs.)
        if (!count || *count < 0 || *count != std::floor(*count) || *count > plyMax(p.count_type)) {
          return Error::configuration(
              fmt::format("{}: {} {}: bad list length of '{}'", source, e.name, item, p.name));
        }
        const bool keep = is_face && static_cast<int>(k) == iface;
        if (keep) {
          corners.clear();
        }
        for (int64_t c = 0; c < static_cast<int64_t>(*count); ++c) {
          const auto value = body.read(p.type);
          if (!value) {
            return Error::configuration(
                fmt::format("{}: {} {}: list '{}' is truncated", source, e.name, item, p.name));
          }
          if (keep) {
            if (*value < 0 || *value != std::floor(*value) ||
                *value > static_cast<double>(std::numeric_limits<uint32_t>::max())) {
              return Error::configuration(
                  fmt::format("{}: face {}: bad vertex index {}", source, item, *value));
            }
            corners.push_back(static_cast<int64_t>(*value));
          }
        }
      }
      if (is_vertex) {
        for (int idx : {ix, iy, iz}) {
          mesh.xyz.push_back(static_cast<float>(values[static_cast<size_t>(idx)]));
        }
        if (iu >= 0) {
          mesh.uv.push_back(static_cast<float>(values[static_cast<size_t>(iu)]));
          mesh.uv.push_back(static_cast<float>(1.0 - values[static_cast<size_t>(iv)]));
        }
        if (ir >= 0) {
          for (int idx : {ib, ig, ir}) {
            const PlyProperty& p = e.properties[static_cast<size_t>(idx)];
            mesh.bgr.push_back(colorByte(values[static_cast<size_t>(idx)], isFloatType(p.type)));
          }
        }
      } else if (is_face) {
        if (corners.size() < 3) {
          return Error::configuration(fmt::format("{}: face {} has {} vertices (at least 3 needed)",
                                                  source, item, corners.size()));
        }
        for (size_t c = 1; c + 1 < corners.size(); ++c) {
          mesh.triangles.push_back(static_cast<uint32_t>(corners[0]));
          mesh.triangles.push_back(static_cast<uint32_t>(corners[c]));
          mesh.triangles.push_back(static_cast<uint32_t>(corners[c + 1]));
        }
      }
    }
  }
  if (!have_vertices) {
    return Error::configuration(fmt::format("{}: PLY file has no vertex element", source));
  }
  if (Status s = validate(mesh, source); !s) {
    return s.error();
  }
  return mesh;
}

Result<MeshData> parseObj(std::string_view text, const std::string& source) {
  std::vector<float> positions;
  std::vector<uint8_t> colors;
  std::vector<float> texcoords;
  bool all_colored = true;
  MeshData mesh;
  std::unordered_map<uint64_t, uint32_t> corner_vertex;     // (v, vt + 1) -> output vertex
  std::vector<std::pair<int64_t, int64_t>> output_corners;  // (v, vt or -1) per output vertex
  bool any_texcoord = false;

  size_t pos = 0;
  int line_number = 0;
  std::vector<uint32_t> face;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) {
      end = text.size();
    }
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const auto words = splitWords(line);
    if (words.empty()) {
      continue;
    }
    auto numbersAfterKeyword = [&](size_t count, std::vector<double>& out) -> Status {
      out.clear();
      for (size_t k = 1; k < words.size(); ++k) {
        const auto value = toDouble(words[k]);
        if (!value) {
          return Error::configuration(
              fmt::format("{}:{}: '{}' is not a finite number", source, line_number, words[k]));
        }
        out.push_back(*value);
      }
      if (out.size() < count) {
        return Error::configuration(fmt::format("{}:{}: '{}' needs at least {} numbers", source,
                                                line_number, words[0], count));
      }
      return Ok{};
    };
    std::vector<double> numbers;
    if (words[0] == "v") {
      if (Status s = numbersAfterKeyword(3, numbers); !s) {
        return s.error();
      }
      for (int k = 0; k < 3; ++k) {
        positions.push_back(static_cast<float>(numbers[static_cast<size_t>(k)]));
      }
      if (numbers.size() >= 6) {
        for (int k : {5, 4, 3}) {
          colors.push_back(colorByte(numbers[static_cast<size_t>(k)], true));
        }
      } else {
        all_colored = false;
        colors.insert(colors.end(), {0, 0, 0});
      }
    } else if (words[0] == "vt") {
      if (Status s = numbersAfterKeyword(1, numbers); !s) {
        return s.error();
      }
      texcoords.push_back(static_cast<float>(numbers[0]));
      texcoords.push_back(static_cast<float>(1.0 - (numbers.size() > 1 ? numbers[1] : 0.0)));
    } else if (words[0] == "f") {
      if (words.size() < 4) {
        return Error::configuration(
            fmt::format("{}:{}: a face needs at least 3 vertices", source, line_number));
      }
      face.clear();
      for (size_t k = 1; k < words.size(); ++k) {
        const std::string_view corner = words[k];
        const size_t slash = corner.find('/');
        auto resolve = [&](std::string_view word, size_t count,
                           const char* what) -> Result<int64_t> {
          const auto index = toInteger(word);
          if (!index || *index == 0) {
            return Error::configuration(
                fmt::format("{}:{}: bad {} index '{}'", source, line_number, what, word));
          }
          const int64_t n = static_cast<int64_t>(count);
          const int64_t resolved = *index > 0 ? *index - 1 : n + *index;
          if (resolved < 0 || resolved >= n) {
            return Error::configuration(
                fmt::format("{}:{}: {} index {} is out of range (there are {} so far)", source,
                            line_number, what, *index, n));
          }
          return resolved;
        };
        Result<int64_t> v = resolve(corner.substr(0, slash), positions.size() / 3, "vertex");
        if (!v) {
          return v.error();
        }
        int64_t vt = -1;
        if (slash != std::string_view::npos) {
          std::string_view rest = corner.substr(slash + 1);
          const size_t slash2 = rest.find('/');
          const std::string_view tex = rest.substr(0, slash2);
          if (!tex.empty()) {
            Result<int64_t> t = resolve(tex, texcoords.size() / 2, "texture coordinate");
            if (!t) {
              return t.error();
            }
            vt = *t;
            any_texcoord = true;
          }
        }
        const uint64_t key = (static_cast<uint64_t>(*v) << 32) | static_cast<uint64_t>(vt + 1);
        auto [it, inserted] =
            corner_vertex.try_emplace(key, static_cast<uint32_t>(output_corners.size()));
        if (inserted) {
          output_corners.emplace_back(*v, vt);
        }
        face.push_back(it->second);
      }
      for (size_t c = 1; c + 1 < face.size(); ++c) {
        mesh.triangles.insert(mesh.triangles.end(), {face[0], face[c], face[c + 1]});
      }
    }
    // vn, vp, g, o, s, usemtl, mtllib, l, p ...: not needed for the geometry.
  }

  mesh.xyz.reserve(3 * output_corners.size());
  for (const auto& [v, vt] : output_corners) {
    for (int k = 0; k < 3; ++k) {
      mesh.xyz.push_back(positions[3 * static_cast<size_t>(v) + static_cast<size_t>(k)]);
    }
    if (any_texcoord) {
      mesh.uv.push_back(vt >= 0 ? texcoords[2 * static_cast<size_t>(vt)] : 0.0f);
      mesh.uv.push_back(vt >= 0 ? texcoords[2 * static_cast<size_t>(vt) + 1] : 0.0f);
    }
    if (all_colored && !positions.empty()) {
      for (int k = 0; k < 3; ++k) {
        mesh.bgr.push_back(colors[3 * static_cast<size_t>(v) + static_cast<size_t>(k)]);
      }
    }
  }
  if (Status s = validate(mesh, source); !s) {
    return s.error();
  }
  return mesh;
}

Result<MeshData> loadMeshFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return Error::configuration(
        fmt::format("mesh file '{}' does not exist or is not a file", path.string()));
  }
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension != ".ply" && extension != ".obj") {
    return Error::configuration(fmt::format(
        "mesh file '{}': unknown extension '{}' (use .ply or .obj)", path.string(), extension));
  }
  Result<std::string> bytes = readTextFile(path, "mesh file");
  if (!bytes) {
    return bytes.error();
  }
  const std::string& data = *bytes;
  return extension == ".ply" ? parsePly(data, path.string()) : parseObj(data, path.string());
}

}  // namespace lenslet

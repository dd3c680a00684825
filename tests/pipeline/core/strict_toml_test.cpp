// The one strict TOML reader (pipeline/core/strict_toml.h) and readTextFile:
// each kind of read, the one wording of its messages (file:line:column: key =
// value: problem), and the one index base (arrays count from 1). The file
// formats built on it test what they read, not the wording again.

#include "pipeline/core/strict_toml.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/core/text_file.h"
#include "pipeline/core/toml_names.h"

namespace lenslet {
namespace {

// A parsed document that outlives the readers over it.
class Doc {
 public:
  explicit Doc(std::string_view text) {
    Result<toml::table> parsed = parseTomlDocument(text, "t.toml");
    EXPECT_TRUE(parsed.ok()) << parsed.error().message;
    if (parsed) {
      table_ = std::move(parsed).value();
    }
  }
  TomlReader root() const { return TomlReader(&table_, "t.toml"); }

 private:
  toml::table table_;
};

// The message of the document's first error ("" when there is none).
std::string messageOf(TomlReader& r) {
  const Status s = r.finish();
  if (s) {
    return "";
  }
  EXPECT_EQ(s.error().kind, ErrorKind::Configuration);
  return s.error().message;
}

TEST(StrictToml, IntegersWithRangeAndUnit) {
  const Doc doc("[a]\ncount = 30\nbig = 501\n");
  TomlReader a = doc.root().table("a");
  int count = 0;
  EXPECT_TRUE(a.get("count", count, 1, 500, "lenses"));
  EXPECT_EQ(count, 30);
  int absent = 7;
  EXPECT_FALSE(a.get("absent", absent, 1, 500));
  EXPECT_EQ(absent, 7);  // absent keys keep their defaults
  int big = 3;
  EXPECT_FALSE(a.get("big", big, 1, 500, "lenses"));
  EXPECT_EQ(big, 3);  // refused values are not written
  EXPECT_EQ(messageOf(a), "t.toml:3:7: a.big = 501: out of range; allowed 1 .. 500 (lenses)");
}

TEST(StrictToml, IntegerRefusesAFloat) {
  const Doc doc("count_x = 30.0\n");
  TomlReader r = doc.root();
  int v = 0;
  EXPECT_FALSE(r.get("count_x", v, 1, 500, "lenses"));
  EXPECT_EQ(messageOf(r),
            "t.toml:1:11: count_x = 30.0: wrong type (a float); allowed an integer in 1 .. 500 "
            "(lenses)");
}

TEST(StrictToml, NumbersTakeIntegersAndRefuseNanAndInfinity) {
  const Doc doc("a = 5\nb = 0.25\nc = nan\n");
  TomlReader r = doc.root();
  double a = 0, b = 0, c = 1;
  EXPECT_TRUE(r.get("a", a, 0.1, 50.0, "mm"));
  EXPECT_TRUE(r.get("b", b, 0.0, 1.0));
  EXPECT_EQ(a, 5.0);
  EXPECT_EQ(b, 0.25);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(r.get("c", c, -inf, inf));  // no bound, but finite
  EXPECT_EQ(c, 1.0);
  EXPECT_EQ(messageOf(r), "t.toml:3:5: c = nan: out of range; allowed any finite number");
}

TEST(StrictToml, OutOfRangeNumberNamesTheRange) {
  const Doc doc("# comment\n[lens_array]\npitch_mm = -5\n");
  TomlReader t = doc.root().table("lens_array");
  double pitch = 5;
  EXPECT_FALSE(t.get("pitch_mm", pitch, 0.1, 50.0, "mm"));
  EXPECT_EQ(messageOf(t),
            "t.toml:3:12: lens_array.pitch_mm = -5: out of range; allowed 0.1 .. 50 (mm)");
}

TEST(StrictToml, PositiveRefusesZero) {
  const Doc doc("fx = 0\nfy = 2\nperiod = 1.5\n");
  TomlReader r = doc.root();
  double fy = 0, period = 0.5;
  EXPECT_TRUE(r.getPositive("fy", fy));
  EXPECT_EQ(fy, 2.0);
  EXPECT_FALSE(r.getPositive("period", period, 1.0, "texture widths"));
  EXPECT_EQ(messageOf(r),
            "t.toml:3:10: period = 1.5: out of range; allowed > 0 and <= 1 (texture widths)");
  const Doc zero("fx = 0\n");
  TomlReader z = zero.root();
  double fx = 1;
  EXPECT_FALSE(z.getPositive("fx", fx, std::numeric_limits<double>::infinity(), "px"));
  EXPECT_EQ(messageOf(z), "t.toml:1:6: fx = 0: out of range; allowed > 0 (px)");
}

TEST(StrictToml, BooleansAndStrings) {
  const Doc doc("on = true\nname = \"x\"\nempty = \"\"\nwrong = 3\n");
  TomlReader r = doc.root();
  bool on = false;
  std::string name, empty = "kept";
  EXPECT_TRUE(r.get("on", on));
  EXPECT_TRUE(on);
  EXPECT_TRUE(r.get("name", name, TomlEmpty::Refused));
  EXPECT_EQ(name, "x");
  EXPECT_FALSE(r.get("empty", empty, TomlEmpty::Refused));
  EXPECT_EQ(empty, "kept");
  EXPECT_EQ(messageOf(r), "t.toml:3:9: empty = \"\": must not be empty");

  const Doc wrong("flag = 3\n");
  TomlReader w = wrong.root();
  EXPECT_FALSE(w.get("flag", on));
  EXPECT_EQ(messageOf(w), "t.toml:1:8: flag = 3: wrong type (an integer); allowed true or false");
  // An empty string is a value like any other where allowed.
  const Doc allowed("serial = \"\"\n");
  TomlReader a = allowed.root();
  std::string serial = "x";
  EXPECT_TRUE(a.get("serial", serial));
  EXPECT_EQ(serial, "");
  EXPECT_EQ(messageOf(a), "");
}

enum class Pickup { Orthoscopic, Direct };

TEST(StrictToml, ChoiceOverNamedValues) {
  const Doc doc("[render]\npickup = \"direct\"\nother = \"ortho\"\nnum = 3\n");
  TomlReader t = doc.root().table("render");
  Pickup p = Pickup::Orthoscopic;
  EXPECT_TRUE(t.choice<Pickup>(
      "pickup", {{"orthoscopic", Pickup::Orthoscopic}, {"direct", Pickup::Direct}}, p));
  EXPECT_EQ(p, Pickup::Direct);
  std::string other = "orthoscopic";
  EXPECT_FALSE(t.choice("other", {"orthoscopic", "direct"}, other));
  EXPECT_EQ(other, "orthoscopic");
  EXPECT_EQ(messageOf(t),
            "t.toml:3:9: render.other = \"ortho\": not a choice; allowed \"orthoscopic\", "
            "\"direct\"");

  const Doc typed("pickup = 3\n");
  TomlReader r = typed.root();
  EXPECT_FALSE(r.choice<Pickup>("pickup", {{"direct", Pickup::Direct}}, p));
  EXPECT_EQ(messageOf(r),
            "t.toml:1:10: pickup = 3: wrong type (an integer); allowed a string, one of "
            "\"direct\"");
}

TEST(StrictToml, ArrayIndicesCountFromOne) {
  const Doc doc("rgb = [0, 256, 0]\n");
  TomlReader r = doc.root();
  std::array<int, 3> rgb{1, 2, 3};
  EXPECT_FALSE(r.get("rgb", rgb, 0, 255));
  EXPECT_EQ(rgb, (std::array<int, 3>{1, 2, 3}));
  EXPECT_EQ(messageOf(r), "t.toml:1:11: rgb[2] = 256: out of range; allowed 0 .. 255");

  const Doc floats("rgb = [0, 1.5, 0]\n");
  TomlReader f = floats.root();
  EXPECT_FALSE(f.get("rgb", rgb, 0, 255));
  EXPECT_EQ(messageOf(f),
            "t.toml:1:11: rgb[2] = 1.5: wrong type (a float); allowed an integer in 0 .. 255");
}

TEST(StrictToml, ArraysOfNumbersWithLength) {
  const Doc doc("k = [0.1, -0.2, 0.001, 0.002]\nshort = [1, 2]\n");
  TomlReader r = doc.root();
  std::vector<double> k;
  EXPECT_TRUE(r.get("k", k, 4, 5, -1.0, 1.0));
  EXPECT_EQ(k, (std::vector<double>{0.1, -0.2, 0.001, 0.002}));
  std::array<double, 3> v{};
  EXPECT_FALSE(r.get("short", v, -10.0, 10.0, "mm"));
  EXPECT_EQ(messageOf(r),
            "t.toml:2:9: short = [1, 2]: wrong length (2 elements); allowed an array of 3 "
            "numbers, each in -10 .. 10 (mm)");

  const Doc positive("size = [1, 0, 2]\n");
  TomlReader p = positive.root();
  EXPECT_FALSE(p.getPositive("size", v));
  EXPECT_EQ(messageOf(p), "t.toml:1:12: size[2] = 0: out of range; allowed > 0");
}

TEST(StrictToml, ArraysOfStrings) {
  const Doc doc("names = [\"a\", \"b\"]\nmixed = [\"a\", 2]\n");
  TomlReader r = doc.root();
  std::vector<std::string> names;
  EXPECT_TRUE(r.get("names", names));
  EXPECT_EQ(names, (std::vector<std::string>{"a", "b"}));
  EXPECT_FALSE(r.get("mixed", names));
  EXPECT_EQ(messageOf(r), "t.toml:2:15: mixed[2] = 2: wrong type (an integer); allowed a string");
}

TEST(StrictToml, ArrayOfMixedValuesReadAsTable) {
  const Doc doc("colors = [\"#ff0000\", [0, 0, 300]]\n");
  TomlReader r = doc.root();
  TomlReader list = r.array("colors", 2, 2, "an array of 2 colours");
  EXPECT_EQ(list.keys(), (std::vector<std::string>{"1", "2"}));
  EXPECT_EQ(list.typeOf("1"), toml::node_type::string);
  std::string first;
  EXPECT_TRUE(list.get("1", first));
  EXPECT_EQ(first, "#ff0000");
  std::array<int, 3> second{};
  EXPECT_FALSE(list.get("2", second, 0, 255));
  EXPECT_EQ(messageOf(r), "t.toml:1:29: colors[2][3] = 300: out of range; allowed 0 .. 255");

  const Doc one("colors = [\"#ff0000\"]\n");
  TomlReader o = one.root();
  EXPECT_FALSE(o.array("colors", 2, 2, "an array of 2 colours").present());
  EXPECT_EQ(messageOf(o),
            "t.toml:1:10: colors = [\"#ff0000\"]: wrong length (1 elements); allowed an array of "
            "2 colours");
}

TEST(StrictToml, SubTablesAndUnknownKeys) {
  const Doc doc("[lens_array]\ncount_x = 30\npich_mm = 5\n");
  TomlReader root = doc.root();
  TomlReader t = root.table("lens_array");
  EXPECT_TRUE(t.present());
  EXPECT_FALSE(root.table("panel").present());  // absent: a reader over nothing
  EXPECT_EQ(root.finish().ok(), true);
  int count = 0;
  double pitch = 0;
  t.get("count_x", count, 1, 500);
  t.get("pitch_mm", pitch, 0.1, 50.0);
  EXPECT_EQ(messageOf(t),
            "t.toml:3:1: lens_array.pich_mm = 5: unknown key; allowed here: count_x, pitch_mm");
}

TEST(StrictToml, UnknownTableAtItsHeader) {
  const Doc doc("[lens_array]\ncount_x = 30\n\n[lens_aray]\ncount_y = 30\n");
  TomlReader root = doc.root();
  root.table("lens_array");
  EXPECT_EQ(messageOf(root), "t.toml:4:2: lens_aray: unknown table; allowed here: lens_array");
}

TEST(StrictToml, WrongTypeOfATable) {
  const Doc doc("lens_array = 5\n");
  TomlReader root = doc.root();
  EXPECT_FALSE(root.table("lens_array").present());
  EXPECT_EQ(messageOf(root),
            "t.toml:1:14: lens_array = 5: wrong type (an integer); allowed a table");
}

TEST(StrictToml, ArraysOfTablesCountFromOne) {
  const Doc doc(
      "[[presets.plane]]\nname = \"near\"\n\n[[presets.plane]]\nname = \"far\"\nfoo = 1\n");
  TomlReader presets = doc.root().table("presets");
  std::vector<TomlReader> planes = presets.tables("plane");
  ASSERT_EQ(planes.size(), 2u);
  EXPECT_EQ(planes[0].path(), "presets.plane[1]");
  EXPECT_EQ(planes[1].path(), "presets.plane[2]");
  std::string name;
  EXPECT_TRUE(planes[0].get("name", name));
  EXPECT_EQ(name, "near");
  EXPECT_TRUE(planes[0].finish().ok());
  planes[1].get("name", name);
  EXPECT_EQ(messageOf(planes[1]),
            "t.toml:6:1: presets.plane[2].foo = 1: unknown key; allowed here: name");

  const Doc wrong("plane = [1, 2]\n");
  TomlReader w = wrong.root();
  EXPECT_TRUE(w.tables("plane").empty());
  EXPECT_EQ(messageOf(w),
            "t.toml:1:9: plane = [1, 2]: wrong type (an array); allowed an array of tables "
            "([[plane]])");
}

TEST(StrictToml, MissingKeyAtTheTableHeader) {
  const Doc doc("x = 1\n[depth]\nwidth = 512\n");
  TomlReader root = doc.root();
  int x = 0;
  EXPECT_TRUE(root.get("x", x, 0, 9));
  TomlReader depth = root.table("depth");
  EXPECT_FALSE(depth.require("fx", "every camera needs fx"));
  EXPECT_EQ(messageOf(depth), "t.toml:2:1: depth.fx: missing (every camera needs fx)");
}

TEST(StrictToml, NeededKeyIsReportedAfterAnUnknownKey) {
  // A misspelt key reads as the typo, not as the key it misses.
  const Doc typo("[depth]\nwidth = 640\nheigth = 480\n");
  TomlReader depth = typo.root().table("depth");
  int width = 0, height = 0;
  EXPECT_TRUE(depth.need("width"));
  EXPECT_FALSE(depth.need("height"));
  depth.get("width", width, 1, 65535);
  depth.get("height", height, 1, 65535);
  EXPECT_FALSE(depth.failed());  // not yet: finish() decides
  EXPECT_EQ(messageOf(depth),
            "t.toml:3:1: depth.heigth = 480: unknown key; allowed here: width, height");
  // Without the typo, the missing key.
  const Doc missing("[depth]\nwidth = 640\n");
  TomlReader d = missing.root().table("depth");
  d.need("width");
  d.need("height", "a camera needs both sides");
  d.get("width", width, 1, 65535);
  d.get("height", height, 1, 65535);
  EXPECT_EQ(messageOf(d), "t.toml:1:1: depth.height: missing (a camera needs both sides)");
}

TEST(StrictToml, CrossKeyFailures) {
  const Doc doc("[mapping]\nnear_mm = 5000\nfar_mm = 4000\n");
  TomlReader m = doc.root().table("mapping");
  double near_mm = 0, far_mm = 0;
  m.get("near_mm", near_mm, 0.0, 20000.0);
  m.get("far_mm", far_mm, 0.0, 20000.0);
  EXPECT_EQ(m.lineOf("far_mm"), 3u);
  EXPECT_EQ(m.lineOf("gap_mm"), 0u);
  m.fail("far_mm", "must be more than mapping.near_mm = 5000");
  m.fail("near_mm", "a second failure is ignored");
  EXPECT_TRUE(m.failed());
  EXPECT_EQ(messageOf(m),
            "t.toml:3:10: mapping.far_mm = 4000: must be more than mapping.near_mm = 5000");

  // A key the file leaves out: at the table.
  const Doc absent("[camera]\nretry_initial_ms = 500\n");
  TomlReader c = absent.root().table("camera");
  c.fail("retry_max_ms", "must be at least camera.retry_initial_ms (500 ms)");
  EXPECT_EQ(messageOf(c),
            "t.toml:1:1: camera.retry_max_ms: must be at least camera.retry_initial_ms (500 ms)");

  // The table as a whole.
  const Doc table("[[faults]]\nkind = \"stall\"\n");
  std::vector<TomlReader> faults = table.root().tables("faults");
  ASSERT_EQ(faults.size(), 1u);
  std::string kind;
  faults[0].get("kind", kind);
  faults[0].failTable("a stall needs duration_ms");
  EXPECT_EQ(messageOf(faults[0]), "t.toml:1:1: faults[1]: a stall needs duration_ms");
}

TEST(StrictToml, CrossTableFailureAtTheFirstKeyRead) {
  const Doc doc("[panel]\nwidth_px = 800\n[eia]\npixels_per_lens = 0\n");
  TomlReader root = doc.root();
  TomlReader panel = root.table("panel");
  TomlReader eia = root.table("eia");
  int width = 0, ppl = 28;
  panel.get("width_px", width, 16, 16384);
  eia.get("pixels_per_lens", ppl, 0, 1000);
  root.failAtFirstOf({"eia.offset_x_px", "eia.pixels_per_lens", "panel.width_px"},
                     "the EIA does not fit");
  EXPECT_EQ(messageOf(root), "t.toml:4:19: eia.pixels_per_lens = 0: the EIA does not fit");
}

TEST(StrictToml, FirstErrorWinsAndLaterReadsAreNoOps) {
  const Doc doc("a = \"x\"\nb = 2\n");
  TomlReader r = doc.root();
  int a = 0, b = 0;
  EXPECT_FALSE(r.get("a", a, 0, 9));
  EXPECT_FALSE(r.get("b", b, 0, 9));
  EXPECT_EQ(b, 0);
  EXPECT_EQ(messageOf(r),
            "t.toml:1:5: a = \"x\": wrong type (a string); allowed an integer in 0 .. 9");
}

TEST(StrictToml, KeysInFileOrderAndSkip) {
  const Doc doc("[camera]\nbackend = \"sim\"\n[camera.sim]\nfps = 30\n[camera.kinect2]\nx = 1\n");
  TomlReader camera = doc.root().table("camera");
  EXPECT_EQ(camera.keys(), (std::vector<std::string>{"backend", "sim", "kinect2"}));
  EXPECT_EQ(camera.typeOf("sim"), toml::node_type::table);
  EXPECT_EQ(camera.typeOf("absent"), toml::node_type::none);
  std::string backend;
  camera.get("backend", backend);
  camera.skip("sim");
  camera.skip("kinect2");
  EXPECT_EQ(messageOf(camera), "");
}

TEST(StrictToml, NoPositionWithoutATable) {
  TomlReader nothing(nullptr, "t.toml", "camera.sim");
  int fps = 30;
  EXPECT_FALSE(nothing.present());
  EXPECT_FALSE(nothing.get("fps", fps, 1, 240));
  EXPECT_EQ(fps, 30);
  EXPECT_TRUE(nothing.finish().ok());
  nothing.failTable("needs a generator");
  EXPECT_EQ(messageOf(nothing), "t.toml: camera.sim: needs a generator");
}

TEST(StrictToml, ValuesAsTomlWritesThem) {
  const Doc doc("a = 5\nb = 5.0\nc = \"q\\\"x\"\nd = [1, [2.5, true]]\ne = 1e300\n");
  const toml::table& t = *doc.root().tableNode();
  EXPECT_EQ(formatTomlValue(*t.get("a")), "5");
  EXPECT_EQ(formatTomlValue(*t.get("b")), "5.0");
  EXPECT_EQ(formatTomlValue(*t.get("c")), "\"q\\\"x\"");
  EXPECT_EQ(formatTomlValue(*t.get("d")), "[1, [2.5, true]]");
  EXPECT_EQ(formatTomlValue(*t.get("e")), "1e+300");
  EXPECT_EQ(formatTomlRange(0.0001, 100, ""), "0.0001 .. 100");
  EXPECT_EQ(formatTomlRange(0.1, 50, "mm"), "0.1 .. 50 (mm)");
}

TEST(StrictToml, ReadTextFileReadsBytesAndNamesThePath) {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "lenslet_strict_toml_test";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "a.toml";
  {
    std::ofstream out(file, std::ios::binary);
    out << std::string("x = 1\r\n\0y", 9);
  }
  Result<std::string> text = readTextFile(file, "camera file");
  ASSERT_TRUE(text.ok()) << text.error().message;
  EXPECT_EQ(*text, std::string("x = 1\r\n\0y", 9));  // unchanged, NUL and CR included

  Result<std::string> missing = readTextFile(dir / "none.toml", "camera file");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().kind, ErrorKind::Configuration);
  EXPECT_EQ(missing.error().message,
            "camera file '" + (dir / "none.toml").string() + "' does not exist");
  Result<std::string> folder = readTextFile(dir, "scene file", ErrorKind::Io);
  ASSERT_FALSE(folder.ok());
  EXPECT_EQ(folder.error().kind, ErrorKind::Io);
  EXPECT_EQ(folder.error().message, "scene file '" + dir.string() + "' is a directory, not a file");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lenslet

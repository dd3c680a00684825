#include "pipeline/core/toml_text_guard.h"

#include <string>
#include <string_view>

#include <gtest/gtest.h>

#include "config/unit_config.h"
#include "pipeline/camera/camera_file.h"
#include "pipeline/core/toml_names.h"

namespace lenslet {
namespace {

using namespace std::string_literals;

// The libFuzzer input of issue 9 that reaches TOML_UNREACHABLE in toml++ 3.3.0.
const std::string kCrashingInput = "CE\xEF\xBB\xBF.md):\n# - Oe_ia "s;

std::string refusal(std::string_view text) {
  const Status s = checkTomlText(text, "t.toml");
  return s ? std::string{} : s.error().message;
}

bool accepted(std::string_view text) {
  return checkTomlText(text, "t.toml").ok();
}

TEST(TomlTextGuard, RefusesTheInputThatCrashedToml) {
  const std::string message = refusal(kCrashingInput);
  EXPECT_NE(message.find("t.toml:1:3: TOML syntax error"), std::string::npos) << message;
  EXPECT_NE(message.find("U+FEFF"), std::string::npos) << message;
  EXPECT_NE(message.find("byte-order mark"), std::string::npos) << message;
  EXPECT_NE(message.find("outside a string or comment"), std::string::npos) << message;
}

TEST(TomlTextGuard, EveryTomlReaderRefusesItBeforeToml) {
  const Result<toml::table> doc = parseTomlDocument(kCrashingInput, "doc.toml");
  ASSERT_FALSE(doc.ok());
  EXPECT_NE(doc.error().message.find("doc.toml:1:3:"), std::string::npos) << doc.error().message;
  const Result<UnitConfig> config = parseUnitConfig(kCrashingInput, "unit.toml");
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.error().message.find("unit.toml:1:3:"), std::string::npos)
      << config.error().message;
  const Result<CameraModel> camera = parseCameraFile(kCrashingInput, "camera.toml");
  ASSERT_FALSE(camera.ok());
  EXPECT_NE(camera.error().message.find("camera.toml:1:3:"), std::string::npos)
      << camera.error().message;
}

TEST(TomlTextGuard, AcceptsNonAsciiInStringsAndComments) {
  const std::string text =
      "# Grüße, café \xE2\x82\xAC\n"
      "name = \"Zürich \xF0\x9F\x98\x80\"  # ☃\n"
      "\"clé\" = 'naïve'\n";
  EXPECT_TRUE(accepted(text)) << refusal(text);
  const Result<toml::table> doc = parseTomlDocument(text, "t.toml");
  ASSERT_TRUE(doc.ok()) << doc.error().message;
  EXPECT_EQ(doc->at("name").value<std::string>(), "Zürich \xF0\x9F\x98\x80");
  EXPECT_EQ(doc->at("clé").value<std::string>(), "naïve");
}

TEST(TomlTextGuard, ColumnsCountCharacters) {
  // a = "ü" é: the é is the 9th character of line 2.
  const std::string message = refusal("x = 1\na = \"ü\" é\n");
  EXPECT_NE(message.find("t.toml:2:9:"), std::string::npos) << message;
  EXPECT_NE(message.find("U+00E9"), std::string::npos) << message;
}

TEST(TomlTextGuard, FollowsMultiLineBasicStrings) {
  // Quotes and line breaks inside, up to two quotes before the closing three.
  const std::string inside = "a = \"\"\"\nü \"\" \"é\"\n\\\"\"\"ö\"\"\"\"\"\nb = 1\n";
  EXPECT_TRUE(accepted(inside)) << refusal(inside);
  EXPECT_TRUE(parseTomlDocument(inside, "t.toml").ok());
  // After the closing quotes the scan is outside again.
  const std::string after = "a = \"\"\"\nü\n\"\"\" ä\n";
  EXPECT_NE(refusal(after).find("t.toml:3:5:"), std::string::npos) << refusal(after);
}

TEST(TomlTextGuard, FollowsLiteralStrings) {
  // No escapes in literal strings: the backslash before the quote ends nothing.
  const std::string literal = "path = 'C:\\ü\\' é\n";
  EXPECT_NE(refusal(literal).find("t.toml:1:16:"), std::string::npos) << refusal(literal);
  const std::string multi = "a = '''\nü '' \"é\n'''''\nb = 2\n";
  EXPECT_TRUE(accepted(multi)) << refusal(multi);
  const Result<toml::table> doc = parseTomlDocument(multi, "t.toml");
  ASSERT_TRUE(doc.ok()) << doc.error().message;
  EXPECT_EQ(doc->at("a").value<std::string>(), "ü '' \"é\n''");
  const std::string after = "a = '''ü''' é\n";
  EXPECT_NE(refusal(after).find("t.toml:1:13:"), std::string::npos) << refusal(after);
}

TEST(TomlTextGuard, FollowsEscapesInBasicStrings) {
  // An escaped quote does not end the string...
  EXPECT_TRUE(accepted("a = \"\\\"ü\"\n"));
  // ...but an escaped backslash does not escape the quote after it.
  const std::string message = refusal("a = \"x\\\\\" é\n");
  EXPECT_NE(message.find("t.toml:1:11:"), std::string::npos) << message;
  // A line break ends a one-line string (toml++ would refuse the string).
  EXPECT_NE(refusal("a = \"abc\nb = é\n").find("t.toml:2:5:"), std::string::npos);
  // A hash inside a string is not a comment.
  EXPECT_NE(refusal("a = \"#\" é\n").find("t.toml:1:9:"), std::string::npos);
}

TEST(TomlTextGuard, RefusesInvalidUtf8Everywhere) {
  const std::string cases[] = {
      "# \xC3\x28\n"s,                // lead byte, then no continuation
      "a = \"\xC0\xAF\"\n"s,          // overlong '/'
      "a = \"\xE0\x80\xAF\"\n"s,      // overlong, three bytes
      "a = \"\xED\xA0\x80\"\n"s,      // a surrogate
      "a = \"\xF4\x90\x80\x80\"\n"s,  // above U+10FFFF
      "a = \"\xFF\"\n"s,              // never in UTF-8
      "a = \"\x80\"\n"s,              // a lone continuation byte
      "# cut short \xE2\x82"s,        // truncated at the end of the text
  };
  for (const std::string& text : cases) {
    const std::string message = refusal(text);
    EXPECT_NE(message.find("invalid UTF-8"), std::string::npos) << text << " -> " << message;
    EXPECT_NE(message.find("t.toml:1:"), std::string::npos) << message;
  }
}

TEST(TomlTextGuard, AcceptsOneLeadingByteOrderMark) {
  const std::string text =
      "\xEF\xBB\xBF"
      "a = 1\n";
  EXPECT_TRUE(accepted(text)) << refusal(text);
  const Result<toml::table> doc = parseTomlDocument(text, "t.toml");
  ASSERT_TRUE(doc.ok()) << doc.error().message;
  EXPECT_EQ(doc->at("a").value<int64_t>(), 1);
  // A second one is a character outside a string.
  EXPECT_NE(refusal("\xEF\xBB\xBF\xEF\xBB\xBF"
                    "a = 1\n")
                .find("U+FEFF"),
            std::string::npos);
}

TEST(TomlTextGuard, LeavesOtherSyntaxErrorsToToml) {
  EXPECT_TRUE(accepted("a = = 1\n[unclosed\n"));
  const Result<toml::table> doc = parseTomlDocument("a = = 1\n", "t.toml");
  ASSERT_FALSE(doc.ok());
  EXPECT_NE(doc.error().message.find("t.toml:1:"), std::string::npos);
}

}  // namespace
}  // namespace lenslet

#include "pipeline/core/toml_text_guard.h"

#include <cstdint>
#include <optional>
#include <vector>

#include <fmt/format.h>

namespace lenslet {

namespace {

// One UTF-8 sequence: its code point and length, or what is wrong with it.
struct Decoded {
  char32_t code_point = 0;
  size_t length = 0;
  const char* problem = nullptr;  // set if the bytes are not UTF-8
};

bool isContinuation(unsigned char byte) {
  return (byte & 0xC0) == 0x80;
}

// The sequence starting with a byte >= 0x80 at text[at] (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF).
Decoded decodeUtf8(std::string_view text, size_t at) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[at + k]); };
  const unsigned char lead = byte(0);
  size_t length = 0;
  char32_t code_point = 0;
  if (isContinuation(lead)) {
    return {0, 1, "a continuation byte without a leading byte"};
  }
  if (lead == 0xC0 || lead == 0xC1) {
    return {0, 1, "an overlong encoding"};
  }
  if (lead < 0xE0) {
    length = 2;
    code_point = lead & 0x1F;
  } else if (lead < 0xF0) {
    length = 3;
    code_point = lead & 0x0F;
  } else if (lead < 0xF5) {
    length = 4;
    code_point = lead & 0x07;
  } else {
    return {0, 1, "a byte that never appears in UTF-8"};
  }
  if (text.size() - at < length) {
    return {0, 1, "a sequence cut short"};
  }
  for (size_t k = 1; k < length; ++k) {
    if (!isContinuation(byte(k))) {
      return {0, 1, "a sequence cut short"};
    }
    code_point = (code_point << 6) | (byte(k) & 0x3F);
  }
  if ((length == 3 && code_point < 0x800) || (length == 4 && code_point < 0x10000)) {
    return {0, 1, "an overlong encoding"};
  }
  if (code_point >= 0xD800 && code_point <= 0xDFFF) {
    return {0, 1, "a UTF-16 surrogate"};
  }
  if (code_point > 0x10FFFF) {
    return {0, 1, "a code point above U+10FFFF"};
  }
  return {code_point, length, nullptr};
}

enum class Context {
  Outside,
  Comment,
  BasicString,
  MultiLineBasic,
  LiteralString,
  MultiLineLiteral
};

// Number of `quote` characters in a row from text[at].
size_t runOf(std::string_view text, size_t at, char quote) {
  size_t n = 0;
  while (at + n < text.size() && text[at + n] == quote) {
    ++n;
  }
  return n;
}

bool isAsciiSpace(char c) {
  return c == ' ' || c == '\t';
}

// Where toml++ ends a bare value (is_value_terminator, ASCII part).
bool endsBareValue(unsigned char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ',' || c == ']' || c == '}' ||
         c == '#';
}

// Whether a quote after `last` (outside strings) starts a string: after
// whitespace, a line break, '=', '[', '{', ',' or a key's '.'. After anything
// else it is part of a bare token, as toml++ reads it.
bool startsString(char last) {
  return last == ' ' || last == '\t' || last == '\n' || last == '\r' || last == '=' ||
         last == '[' || last == '{' || last == ',' || last == '.';
}

// In a multi-line basic string, toml++ 3.3.0 asks is_whitespace (and so
// reaches its TOML_UNREACHABLE) of the character after a backslash, of the
// characters after a backslash and spaces, and of the first character after
// a line-ending backslash's line breaks and indentation. The position of a
// non-ASCII character there (text[at] is the backslash), if any. Only the
// last case is valid TOML.
std::optional<size_t> nonAsciiAfterBackslash(std::string_view text, size_t at) {
  size_t k = at + 1;
  while (k < text.size() && isAsciiSpace(text[k])) {
    ++k;
  }
  if (k < text.size() && (text[k] == '\n' || text[k] == '\r')) {
    while (k < text.size() && (isAsciiSpace(text[k]) || text[k] == '\n' || text[k] == '\r')) {
      ++k;
    }
  }
  if (k < text.size() && static_cast<unsigned char>(text[k]) >= 0x80) {
    return k;
  }
  return std::nullopt;
}

}  // namespace

Status checkTomlText(std::string_view text, const std::string& source_name) {
  size_t line = 1;
  size_t column = 1;
  const auto refuse = [&](const std::string& what) {
    return Error::configuration(
        fmt::format("{}:{}:{}: TOML syntax error: {}", source_name, line, column, what));
  };

  size_t at = 0;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") {
    at = 3;  // a leading byte-order mark; toml++ skips it
  }
  Context context = Context::Outside;
  bool escaped = false;  // the previous character was a backslash in a basic string
  // Outside strings and comments, as far as needed to know where toml++
  // reads a bare value: the last character, whether a value comes next,
  // whether one is being read, and the arrays and inline tables open.
  char last = '\n';
  bool expect_value = false;
  bool bare_value = false;
  std::vector<char> containers;
  while (at < text.size()) {
    const auto c = static_cast<unsigned char>(text[at]);
    if (c >= 0x80) {
      const Decoded d = decodeUtf8(text, at);
      if (d.problem != nullptr) {
        return refuse(fmt::format("invalid UTF-8 at byte 0x{:02X} ({})", c, d.problem));
      }
      if (context == Context::Outside) {
        return refuse(fmt::format(
            "the non-ASCII character U+{:04X}{} is outside a string or comment (TOML allows "
            "non-ASCII characters only in strings and comments)",
            static_cast<uint32_t>(d.code_point),
            d.code_point == 0xFEFF ? " (a byte-order mark)" : ""));
      }
      escaped = false;
      at += d.length;
      ++column;
      continue;
    }

    size_t advance = 1;
    const bool was_escaped = escaped;
    escaped = false;
    switch (context) {
      case Context::Outside:
        if (bare_value && !endsBareValue(c)) {
          break;  // quotes too: toml++ reads the token to its end
        }
        bare_value = false;
        if (c == '#') {
          context = Context::Comment;
        } else if ((c == '"' || c == '\'') && startsString(last)) {
          const bool multi_line = runOf(text, at, static_cast<char>(c)) >= 3;
          advance = multi_line ? 3 : 1;
          if (c == '"') {
            context = multi_line ? Context::MultiLineBasic : Context::BasicString;
          } else {
            context = multi_line ? Context::MultiLineLiteral : Context::LiteralString;
          }
          expect_value = false;
        } else if (c == '=') {
          expect_value = true;
        } else if (c == '[' || c == '{') {
          if (expect_value) {  // an array or inline table, not a table header
            containers.push_back(static_cast<char>(c));
            expect_value = c == '[';
          }
        } else if (c == ']' || c == '}') {
          if (!containers.empty() && containers.back() == (c == ']' ? '[' : '{')) {
            containers.pop_back();
          }
          expect_value = false;
        } else if (c == ',') {
          expect_value = !containers.empty() && containers.back() == '[';
        } else if (c == '\n') {
          expect_value = expect_value && !containers.empty();
        } else if (expect_value && c != ' ' && c != '\t' && c != '\r') {
          // A number, boolean, date or anything else but a string: toml++
          // looks ahead to its end (the next whitespace, ',', ']', '}' or
          // '#') asking whether each character is whitespace.
          bare_value = true;
          expect_value = false;
        }
        break;
      case Context::Comment:
        if (c == '\n') {
          context = Context::Outside;
        }
        break;
      case Context::BasicString:
      case Context::LiteralString:
        // A line break ends a one-line string; toml++ reports the missing
        // quote, and the scan goes on outside strings.
        if (c == '\n') {
          context = Context::Outside;
        } else if (was_escaped) {
          // The escaped character: a quote does not end the string.
        } else if (context == Context::BasicString && c == '\\') {
          escaped = true;
        } else if ((context == Context::BasicString && c == '"') ||
                   (context == Context::LiteralString && c == '\'')) {
          context = Context::Outside;
        }
        break;
      case Context::MultiLineBasic:
      case Context::MultiLineLiteral: {
        const char quote = context == Context::MultiLineBasic ? '"' : '\'';
        if (was_escaped) {
          break;
        }
        if (context == Context::MultiLineBasic && c == '\\') {
          if (const std::optional<size_t> bad = nonAsciiAfterBackslash(text, at)) {
            // Only ASCII lies between: count its lines and columns.
            for (size_t k = at; k < *bad; ++k) {
              column = text[k] == '\n' ? 1 : column + 1;
              line += text[k] == '\n' ? 1 : 0;
            }
            const Decoded d = decodeUtf8(text, *bad);
            if (d.problem != nullptr) {
              return refuse(fmt::format("invalid UTF-8 at byte 0x{:02X} ({})",
                                        static_cast<unsigned char>(text[*bad]), d.problem));
            }
            const auto code = static_cast<uint32_t>(d.code_point);
            return refuse(fmt::format(
                "the non-ASCII character U+{:04X} right after a backslash, or first after a "
                "line-ending backslash, in a multi-line string (toml++ 3.3.0 cannot read it "
                "there; write it as {})",
                code,
                code > 0xFFFF ? fmt::format("\\U{:08X}", code) : fmt::format("\\u{:04X}", code)));
          }
          escaped = true;
        } else if (c == static_cast<unsigned char>(quote)) {
          // Three quotes end the string; up to two more before them belong
          // to its content ("""a""""" is the string a"").
          const size_t run = runOf(text, at, quote);
          advance = run;
          if (run >= 3) {
            advance = run > 5 ? 5 : run;
            context = Context::Outside;
          }
        }
        break;
      }
    }
    if (context == Context::Outside) {
      last = text[at + advance - 1];
    }
    for (size_t k = 0; k < advance; ++k) {
      if (text[at + k] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    at += advance;
  }
  return Ok{};
}

}  // namespace lenslet

#pragma once
// A check of TOML text before toml++ reads it. toml++ 3.3.0 (Debian 12)
// reaches TOML_UNREACHABLE, undefined behaviour, on some non-ASCII characters
// outside strings and comments (e.g. a byte-order mark after a bare key).
// TOML allows non-ASCII only inside strings (basic, literal, multi-line; keys
// in quotes are strings too) and comments, so this refuses:
//
//  - bytes that are not UTF-8 (stray continuation bytes, truncated or
//    overlong sequences, surrogates, code points above U+10FFFF), anywhere;
//  - a non-ASCII character outside a string or a comment.
//
// One byte-order mark (U+FEFF) at the very start of the text is accepted, as
// toml++ skips it and editors on some systems write one.
//
// The scanner follows TOML's string and comment syntax only as far as it must
// to know where strings and comments are; every other syntax error is left to
// toml++ to report.

#include <string>
#include <string_view>

#include "pipeline/core/result.h"

namespace lenslet {

// Ok, or "<source>:<line>:<column>: TOML syntax error: <what>", with line and
// column counted from 1 (columns in characters, as toml++ counts them).
Status checkTomlText(std::string_view text, const std::string& source_name);

}  // namespace lenslet

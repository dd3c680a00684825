#pragma once
// Force-included (-include) in the fuzz build, which compiles toml++
// header-only with assert() on. Debian's libtomlplusplus is built by GCC with
// NDEBUG, where TOML_ASSERT and TOML_ASSERT_ASSUME expand to nothing (GCC 12
// has no __builtin_assume): the checks after them handle what they assert.
// The same here, so that the fuzzers report what the library we ship with
// does, TOML_UNREACHABLE (__builtin_unreachable, seen by UBSan) included,
// and not assertions that are not in it.
#define TOML_ASSERT(expr) static_cast<void>(0)

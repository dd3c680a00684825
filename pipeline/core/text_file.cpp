#include "pipeline/core/text_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <system_error>

#include <fmt/format.h>

namespace lenslet {

Result<std::string> readTextFile(const std::filesystem::path& path, std::string_view what,
                                 ErrorKind kind) {
  const auto fail = [&](std::string message) { return Error{kind, std::move(message)}; };
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return fail(fmt::format("{} '{}' does not exist", what, path.string()));
  }
  if (std::filesystem::is_directory(path, ec)) {
    return fail(fmt::format("{} '{}' is a directory, not a file", what, path.string()));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return fail(fmt::format("cannot open {} '{}': {}", what, path.string(), std::strerror(errno)));
  }
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    return fail(fmt::format("cannot read {} '{}'", what, path.string()));
  }
  return text;
}

}  // namespace lenslet

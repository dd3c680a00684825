#pragma once
// Reading a whole file into memory, with one wording for what can go wrong.
// Every file format (configuration, camera files, scenes, meshes, button
// scripts, recordings) reads its file through this, not a stream copy of its
// own.

#include <filesystem>
#include <string>
#include <string_view>

#include "pipeline/core/result.h"

namespace lenslet {

// The bytes of `path`, unchanged. `what` names the file in messages
// ("camera file", "scene file"); the message is one of
//   <what> '<path>' does not exist
//   <what> '<path>' is a directory, not a file
//   cannot open <what> '<path>': <strerror>
//   cannot read <what> '<path>'
// The kind is the caller's: ErrorKind::Configuration (the default) for a file
// the configuration or the command line names, which the user has to fix;
// ErrorKind::Io for a file Lenslet wrote itself.
Result<std::string> readTextFile(const std::filesystem::path& path, std::string_view what,
                                 ErrorKind kind = ErrorKind::Configuration);

}  // namespace lenslet

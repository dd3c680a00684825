#pragma once
// Where the files that Lenslet ships are found: camera files, scene files and
// the real RGB-D frame that `lenslet bench` renders. An installed binary
// finds them under its own prefix (<prefix>/bin/../share/lenslet, which
// also holds for a staged DESTDIR tree), then under the prefix it was
// configured for; a binary run from its build tree finds them in the source
// tree first, so that a stale install never shadows the checkout.

#include <filesystem>
#include <optional>
#include <string_view>
#include <vector>

namespace lenslet {

enum class ShippedKind {
  Cameras,  // source: config/cameras/      installed: share/lenslet/cameras/
  Scenes,   // source: sim/scenes/          installed: share/lenslet/scenes/
  Rgbd,     // source: tests/data/rgbd/     installed: share/lenslet/rgbd/
};

// The folders searched for `kind`, in order; only existing ones.
std::vector<std::filesystem::path> shippedDirs(ShippedKind kind);

// The first `dirs / name` that exists (a file or a folder).
std::optional<std::filesystem::path> findShipped(ShippedKind kind, std::string_view name);

// Where the search starts, for tests: the running executable's path.
std::filesystem::path runningExecutable();

}  // namespace lenslet

#include "pipeline/core/shipped_files.h"

#include <string>
#include <system_error>

#ifndef LENSLET_SOURCE_DIR
#error "LENSLET_SOURCE_DIR must be defined (pipeline/CMakeLists.txt does)"
#endif
#ifndef LENSLET_BINARY_DIR
#error "LENSLET_BINARY_DIR must be defined (pipeline/CMakeLists.txt does)"
#endif
#ifndef LENSLET_INSTALL_DATA_DIR
#error "LENSLET_INSTALL_DATA_DIR must be defined (pipeline/CMakeLists.txt does)"
#endif

namespace lenslet {

namespace fs = std::filesystem;

namespace {

fs::path sourceDir(ShippedKind kind) {
  const fs::path root(LENSLET_SOURCE_DIR);
  switch (kind) {
    case ShippedKind::Cameras:
      return root / "config" / "cameras";
    case ShippedKind::Scenes:
      return root / "sim" / "scenes";
    case ShippedKind::Rgbd:
      return root / "tests" / "data" / "rgbd";
  }
  return root;
}

const char* installedName(ShippedKind kind) {
  switch (kind) {
    case ShippedKind::Cameras:
      return "cameras";
    case ShippedKind::Scenes:
      return "scenes";
    case ShippedKind::Rgbd:
      return "rgbd";
  }
  return "";
}

bool isInside(const fs::path& path, const fs::path& dir) {
  const std::string p = path.lexically_normal().string();
  const std::string d = dir.lexically_normal().string();
  return !d.empty() && p.size() > d.size() && p.compare(0, d.size(), d) == 0 &&
         (d.back() == '/' || p[d.size()] == '/');
}

}  // namespace

fs::path runningExecutable() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

std::vector<fs::path> shippedDirs(ShippedKind kind) {
  const fs::path exe = runningExecutable();
  std::vector<fs::path> candidates;
  const bool in_build_tree = !exe.empty() && isInside(exe, fs::path(LENSLET_BINARY_DIR));
  if (in_build_tree) {
    candidates.push_back(sourceDir(kind));
  }
  if (!exe.empty()) {
    // <prefix>/bin/lenslet or <prefix>/sbin/lensletd -> <prefix>/share/lenslet
    candidates.push_back(exe.parent_path().parent_path() / "share" / "lenslet" /
                         installedName(kind));
  }
  candidates.push_back(fs::path(LENSLET_INSTALL_DATA_DIR) / installedName(kind));
  if (!in_build_tree) {
    candidates.push_back(sourceDir(kind));
  }
  std::vector<fs::path> out;
  std::error_code ec;
  for (const fs::path& dir : candidates) {
    if (fs::is_directory(dir, ec)) {
      bool seen = false;
      for (const fs::path& o : out) {
        seen = seen || fs::equivalent(o, dir, ec);
      }
      if (!seen) {
        out.push_back(dir);
      }
    }
  }
  return out;
}

std::optional<fs::path> findShipped(ShippedKind kind, std::string_view name) {
  std::error_code ec;
  for (const fs::path& dir : shippedDirs(kind)) {
    fs::path candidate = dir / std::string(name);
    if (fs::exists(candidate, ec)) {
      return candidate;
    }
  }
  return std::nullopt;
}

}  // namespace lenslet

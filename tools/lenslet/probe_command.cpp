// lenslet probe: the cameras every registered backend can see, without
// opening a stream (a user's first step when setting up a unit).

#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "hal/backend_registry.h"
#include "tools/lenslet/backends.h"
#include "tools/lenslet/commands.h"

namespace lenslet::tool {

namespace {

std::string join(const std::vector<std::string>& parts, const char* separator) {
  std::string out;
  for (const std::string& part : parts) {
    out += (out.empty() ? "" : separator) + part;
  }
  return out;
}

int runProbe() {
  registerToolBackends();
  const std::vector<hal::CameraInfo> found = hal::probeCameras();
  if (found.empty()) {
    fmt::print(
        "no camera found.\n"
        "hint: check that the camera is plugged in and powered (lsusb lists it), that you may "
        "open it (udev rules, or try as root), and that its backend is built in; registered "
        "camera backends: {}.\n"
        "Without hardware, record the simulator (lenslet record --camera sim --frames 30 --out "
        "DIR) and play it back with the replay camera.\n",
        join(hal::cameraBackends(), ", "));
    return kExitFailure;
  }
  using Row = std::array<std::string, 6>;
  std::vector<Row> rows = {{"BACKEND", "KIND", "ID", "FIRMWARE", "MODES", "PROBLEM"}};
  bool usable = false;
  for (const hal::CameraInfo& info : found) {
    rows.push_back({info.backend, info.kind, info.id, info.firmware.empty() ? "-" : info.firmware,
                    info.modes.empty() ? "-" : join(info.modes, ", "),
                    info.problem.empty() ? "-" : info.problem});
    usable = usable || info.problem.empty();
  }
  std::array<size_t, 6> width{};
  for (const Row& row : rows) {
    for (size_t c = 0; c < row.size(); ++c) {
      width[c] = std::max(width[c], row[c].size());
    }
  }
  for (const Row& row : rows) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c) {
      line += c + 1 < row.size() ? fmt::format("{:<{}}  ", row[c], width[c]) : row[c];
    }
    fmt::print("{}\n", line);
  }
  if (!usable) {
    fmt::print("hint: every camera found has a problem (last column); fix it and probe again.\n");
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

Runner addProbeCommand(CLI::App& app) {
  app.add_subcommand("probe",
                     "List the cameras the backends can see (exit 0: at least one usable, "
                     "1: none)");
  return [] { return runProbe(); };
}

}  // namespace lenslet::tool

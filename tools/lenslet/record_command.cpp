// lenslet record: frames of a camera (by backend name) to a recording folder
// (hal/replay/recording_layout.h) that the "replay" camera plays back.

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <variant>

#include <fmt/core.h>
#include <poll.h>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/replay/recording_writer.h"
#include "pipeline/core/strict_toml.h"
#include "pipeline/core/text_file.h"
#include "pipeline/core/toml_names.h"
#include "tools/lenslet/backends.h"
#include "tools/lenslet/commands.h"
#include "tools/lenslet/tool_support.h"

namespace lenslet::tool {

namespace {

namespace fs = std::filesystem;

struct RecordOptions {
  std::string camera;
  std::string config;
  uint64_t frames = 0;  // 0: no limit
  double seconds = 0;   // 0: no limit
  std::string out;
};

volatile std::sig_atomic_t g_interrupted = 0;

extern "C" void onInterrupt(int /*signal*/) {
  g_interrupted = 1;
}

// SIGINT sets a flag for the loop below instead of ending the process, for
// as long as a recording runs. Without SA_RESTART, poll() returns at once.
class InterruptGuard {
 public:
  InterruptGuard() {
    g_interrupted = 0;
    struct sigaction action {};
    action.sa_handler = &onInterrupt;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &previous_);
  }
  ~InterruptGuard() { sigaction(SIGINT, &previous_, nullptr); }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  struct sigaction previous_ {};
};

// The [camera.NAME] table of the config file, parsed and kept alive for the
// factory. The rest of the file is the service's business and not checked.
struct CameraSettings {
  toml::table document;
  const toml::table* table = nullptr;
};

Result<CameraSettings> readCameraSettings(const std::string& path, const std::string& name) {
  CameraSettings settings;
  if (path.empty()) {
    return settings;
  }
  Result<std::string> text = readTextFile(path, "configuration file");
  if (!text) {
    return text.error();
  }
  Result<toml::table> document = parseTomlDocument(*text, path);
  if (!document) {
    return document.error();
  }
  settings.document = std::move(document).value();
  TomlReader root(&settings.document, path);
  settings.table = root.table("camera").table(name).tableNode();
  if (Status s = root.status(); !s) {
    return s.error();
  }
  return settings;
}

class Progress {
 public:
  explicit Progress(const RecordOptions& o) : o_(o) {}

  // Rewrites the line in place, at most ~10 times a second unless forced.
  void show(uint64_t recorded, uint64_t dropped, double elapsed_s, bool force) {
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_ < std::chrono::milliseconds(100)) {
      return;
    }
    last_ = now;
    std::string line = o_.frames > 0 ? fmt::format("recorded {}/{} frames", recorded, o_.frames)
                                     : fmt::format("recorded {} frames", recorded);
    if (o_.seconds > 0) {
      line += fmt::format(" ({:.1f}/{:.1f} s)", std::min(elapsed_s, o_.seconds), o_.seconds);
    }
    line += fmt::format(", {} dropped", dropped);
    fmt::print("\r{:<{}}", line, width_);
    width_ = std::max(width_, line.size());
    std::fflush(stdout);
    visible_ = true;
  }

  // Ends the line, so that a message can follow.
  void breakLine() {
    if (visible_) {
      fmt::print("\n");
      std::fflush(stdout);
      visible_ = false;
    }
  }

 private:
  const RecordOptions& o_;
  std::chrono::steady_clock::time_point last_{};
  size_t width_ = 0;
  bool visible_ = false;
};

int runRecord(const RecordOptions& o) {
  const std::string cmd = "record";
  registerToolBackends();
  const auto names = hal::cameraBackends();
  if (std::find(names.begin(), names.end(), o.camera) == names.end()) {
    std::string known;
    for (const std::string& n : names) {
      known += (known.empty() ? "" : ", ") + n;
    }
    reportError(
        cmd, fmt::format("--camera {}: unknown camera backend (registered: {})", o.camera, known));
    return kExitUsage;
  }
  Result<CameraSettings> settings = readCameraSettings(o.config, o.camera);
  if (!settings) {
    reportError(cmd, settings.error().message);
    return kExitFailure;
  }
  hal::SteadyClock clock;  // before the camera, which uses it
  const hal::BackendContext ctx{clock, settings->table, o.config, "camera." + o.camera,
                                o.config.empty() ? fs::path() : fs::path(o.config).parent_path()};
  Result<std::unique_ptr<hal::DepthCamera>> made = hal::createCamera(o.camera, ctx);
  if (!made) {
    reportError(cmd, made.error().message);
    return kExitFailure;
  }
  hal::DepthCamera& camera = **made;

  std::error_code ec;
  const bool out_existed = fs::exists(o.out, ec);
  Result<hal::replay::RecordingWriter> writer = hal::replay::RecordingWriter::create(o.out);
  if (!writer) {
    reportError(cmd, "--out " + writer.error().message);
    return kExitFailure;
  }

  const InterruptGuard interrupt_guard;
  if (Status s = camera.start(); !s) {
    reportError(cmd, fmt::format("camera '{}' did not start: {}", o.camera, s.error().message));
    // Nothing was recorded: leave --out as it was (absent or empty).
    if (!out_existed) {
      fs::remove_all(o.out, ec);
    } else {
      for (const fs::directory_entry& entry : fs::directory_iterator(o.out, ec)) {
        fs::remove_all(entry.path(), ec);
      }
    }
    return kExitFailure;
  }
  const auto begin = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  };
  Progress progress(o);
  const auto dropped = [&] {
    const hal::CameraStats s = camera.stats();
    return s.dropped_in_mailbox + s.frames_missing;
  };
  std::optional<Error> failure;
  bool done = false;
  progress.show(0, 0, 0, true);

  // Takes everything waiting; false once the recording is complete or failed.
  const auto takeAll = [&] {
    while (std::optional<hal::CameraMessage> m = camera.take()) {
      if (auto* frame = std::get_if<RgbdFrame>(&*m)) {
        if (Status s = writer->append(*frame); !s) {
          failure = s.error();
          return false;
        }
        if (o.frames > 0 && writer->frameCount() >= o.frames) {
          return false;
        }
      } else {
        const auto& change = std::get<hal::CameraStateChange>(*m);
        if (change.event != hal::CameraEvent::Streaming) {
          progress.breakLine();
          fmt::print(stderr, "lenslet record: camera {}{}{}\n", hal::toString(change.event),
                     change.reason.empty() ? "" : ": ", change.reason);
        }
      }
    }
    return true;
  };

  while (!done && !g_interrupted) {
    int timeout_ms = 100;  // progress, --seconds and a missed signal
    if (o.seconds > 0) {
      const double left = o.seconds - elapsed();
      if (left <= 0) {
        break;
      }
      timeout_ms = std::clamp(static_cast<int>(left * 1000.0) + 1, 1, timeout_ms);
    }
    pollfd p{camera.eventFd(), POLLIN, 0};
    const int n = ::poll(&p, 1, timeout_ms);
    if (n < 0 && errno != EINTR) {
      failure =
          Error::configuration(fmt::format("poll on the camera failed: {}", std::strerror(errno)));
      break;
    }
    if (n > 0) {
      done = !takeAll();
    }
    progress.show(writer->frameCount(), dropped(), elapsed(), false);
  }
  if (g_interrupted && !done) {
    takeAll();  // what had arrived before Ctrl-C is kept too
  }
  const hal::CameraStats stats = camera.stats();
  camera.stop();
  progress.show(writer->frameCount(), stats.dropped_in_mailbox + stats.frames_missing, elapsed(),
                true);
  progress.breakLine();
  if (failure) {
    reportError(cmd, failure->message + fmt::format(" ({} frames recorded before it are kept)",
                                                    writer->frameCount()));
    return kExitFailure;
  }
  fmt::print(
      "{}recorded {} frames in {:.1f} s to {} ({} dropped in the mailbox, {} missing in sequence "
      "gaps, {} stalls, {} disconnects); {} kept the camera's JPEG as sent\n",
      g_interrupted ? "interrupted: " : "", writer->frameCount(), elapsed(), o.out,
      stats.dropped_in_mailbox, stats.frames_missing, stats.stalls, stats.disconnects,
      writer->colorAsSentCount());
  return kExitOk;
}

}  // namespace

Runner addRecordCommand(CLI::App& app) {
  auto o = std::make_shared<RecordOptions>();
  CLI::App* sub = app.add_subcommand(
      "record",
      "Record a camera's frames to a folder the replay camera plays (Ctrl-C stops and keeps them)");
  sub->add_option("--camera", o->camera, "Camera backend name (e.g. sim, replay)")->required();
  sub->add_option("--config", o->config,
                  "Configuration whose [camera.NAME] table sets the camera; defaults if omitted")
      ->check(CLI::ExistingFile);
  CLI::Option* frames = sub->add_option("--frames", o->frames, "Stop after N frames")
                            ->check(CLI::Range(1, 10'000'000));
  CLI::Option* seconds = sub->add_option("--seconds", o->seconds, "Stop after S seconds")
                             ->check(finiteNumber(0.001, 1e6, false));
  frames->excludes(seconds);
  sub->add_option("--out", o->out, "New or empty folder for the recording")->required();
  return [o] { return runRecord(*o); };
}

}  // namespace lenslet::tool

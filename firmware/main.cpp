// lensletd: the Lenslet kiosk service. See firmware/service.h for what it
// does, README.md for how to run it, systemd/lenslet.service for how the
// unit starts it.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <thread>

#include <CLI/CLI.hpp>

#include "config/unit_config.h"
#include "firmware/devices.h"
#include "firmware/exit_codes.h"
#include "firmware/live_bench.h"
#include "firmware/log.h"
#include "firmware/notifier.h"
#include "firmware/service.h"
#include "firmware/signal_source.h"
#include "firmware/sim_overrides.h"
#include "hal/clock.h"
#include "hal/hardware_backends.h"
#include "hal/log.h"
#include "pipeline/render/embree_isa.h"
#include "sim/hal/sim_backends.h"

namespace {

using namespace lenslet;
using namespace lenslet::firmware;

constexpr const char* kInstalledConfig = "/etc/lenslet/lenslet.toml";

struct Arguments {
  std::optional<std::filesystem::path> config;
  bool sim = false;
  std::optional<std::string> scene;
  std::optional<uint64_t> frames;
  std::optional<std::filesystem::path> buttons;
  std::optional<std::filesystem::path> dump;
  int dump_every = 1;
  std::optional<std::string> camera;
  std::optional<std::filesystem::path> replay;
};

// The configuration as this run uses it: the file (or the built-in
// defaults), then --sim and --camera on top. Also what SIGHUP reloads.
Result<UnitConfig> loadConfiguration(const Arguments& args) {
  Result<UnitConfig> config = defaultUnitConfig();
  if (args.config) {
    config = loadUnitConfig(*args.config);
  } else if (std::error_code ec; std::filesystem::exists(kInstalledConfig, ec)) {
    config = loadUnitConfig(kInstalledConfig);
  }
  if (!config) {
    return config;
  }
  if (args.sim) {
    config = applySimOverrides(std::move(*config), SimOverrides{args.scene, args.buttons});
    if (!config) {
      return config;
    }
  }
  if (args.camera) {
    config = withCameraBackend(std::move(*config), *args.camera);
  }
  if (args.replay) {
    config = withReplayFolder(std::move(*config), *args.replay);
  }
  return config;
}

// Devices that are busy (DRM master held by a desktop) or not yet there at
// boot are tried again for a while before the service gives up; systemd's
// Restart= then takes over.
Result<Devices> createDevicesWithRetry(const UnitConfig& config, hal::Clock& clock,
                                       SignalSource& signals, bool retry) {
  int64_t delay_ms = 500;
  int64_t waited_ms = 0;
  for (;;) {
    Result<Devices> devices = createDevices(config, clock);
    // Only a device may come back; a bad file or an internal error will not.
    if (devices || devices.error().kind != ErrorKind::Device || !retry || waited_ms >= 30000) {
      return devices;
    }
    logWarning("{}; retrying in {} ms", devices.error().message, delay_ms);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    if (signals.take()) {
      return devices;  // SIGTERM (or SIGHUP) while waiting: give up now
    }
    waited_ms += delay_ms;
    delay_ms = std::min<int64_t>(delay_ms * 2, 8000);
  }
}

int runService(const Arguments& args) {
  // First, before any thread exists, so that every thread inherits the mask.
  SignalSource signals;
  sim::registerSimBackends();
  hal::registerHardwareBackends();

  SystemdNotifier notifier;
  Result<UnitConfig> config = loadConfiguration(args);
  if (!config) {
    logError("configuration: {} ({} error)", config.error().message,
             errorKindName(config.error().kind));
    notifier.notify("STATUS=configuration error: " + config.error().message + "\nSTOPPING=1");
    return exitCodeFor(config.error().kind);
  }
  if (config->source.empty()) {
    logNotice("no configuration file ({} is absent); using the built-in defaults",
              kInstalledConfig);
  } else {
    logInfo("configuration: {}", config->source);
  }
  logInfo("camera {}, display {}, buttons {}{}", config->service.camera.backend,
          config->service.display.backend, config->service.buttons.backend,
          args.sim ? " (simulated hardware, simulated time)" : "");
  const EmbreeIsa isa = config->render.embree_isa == EmbreeIsa::Auto ? resolveAutoEmbreeIsa()
                                                                     : config->render.embree_isa;
  logInfo("render: Embree kernels {}{}", embreeIsaName(isa),
          isa == EmbreeIsa::Auto ? " (the best this CPU offers)" : "");

  std::unique_ptr<hal::Clock> clock;
  if (args.sim) {
    clock = std::make_unique<hal::SimulatedClock>();
  } else {
    clock = std::make_unique<hal::SteadyClock>();
  }

  Result<Devices> devices = createDevicesWithRetry(*config, *clock, signals, !args.sim);
  if (!devices) {
    const Error& error = devices.error();
    logError("{} ({} error)", error.message, errorKindName(error.kind));
    notifier.notify("STATUS=" + error.message + "\nSTOPPING=1");
    return exitCodeFor(error.kind);
  }

  ServiceOptions options;
  options.max_frames = args.frames;
  if (args.dump) {
    std::error_code ec;
    std::filesystem::create_directories(*args.dump, ec);
    if (ec) {
      logError("--dump {}: {}", args.dump->string(), ec.message());
      return kExitUsage;
    }
    options.dump_dir = *args.dump;
    options.dump_every = args.dump_every;
  }
  options.reload = [args] { return loadConfiguration(args); };

  Service service(std::move(*config), *clock, std::move(devices->camera),
                  std::move(devices->display), std::move(devices->buttons), notifier, &signals,
                  std::move(options));
  return service.run();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lensletd: the Lenslet light-field kiosk service"};
  Arguments args;
  app.add_option("--config", args.config,
                 std::string("configuration file (default: ") + kInstalledConfig +
                     " if present, else the built-in defaults)");
  app.add_flag("--sim", args.sim,
               "run on the simulated HAL (camera, panel, buttons) and simulated time, as fast as "
               "the machine allows");
  app.add_option("--scene", args.scene,
                 "with --sim: the simulated scene (basic, complicated, multi or a scene file)");
  app.add_option("--frames", args.frames, "stop after N presented frames")
      ->check(CLI::PositiveNumber);
  app.add_option("--buttons", args.buttons,
                 "with --sim: button script, one event a line: <ms> press|release <button>");
  app.add_option("--dump", args.dump,
                 "write presented frames as DIR/panel-N.png and DIR/eia-N.png");
  app.add_option("--dump-every", args.dump_every, "with --dump: every K-th presented frame")
      ->check(CLI::PositiveNumber);
  app.add_option("--camera", args.camera, "camera backend, instead of the configuration's");
  bool bench_live = false;
  LiveBenchOptions bench;
  app.add_flag("--bench-live", bench_live,
               "benchmark instead of serving: a recorded Kinect v2 session at 30 fps through the "
               "USB boundary, decoding, rendering and the simulated panel, on wall-clock time; "
               "prints fps, latency and drops");
  app.add_option("--seconds", bench.seconds, "with --bench-live: seconds measured (after 2 s)")
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--frame", bench.frame_dir,
                 "with --bench-live: folder of depth_0_mm.png, ir_0.png, color_0.png (default: "
                 "the shipped rgbd/kinect2-overhead)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--replay", args.replay,
                 "play a recording (lenslet record --out DIR) instead of the camera")
      ->check(CLI::ExistingDirectory)
      ->excludes("--camera");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }
  if (!args.sim && (args.scene || args.buttons)) {
    std::fprintf(stderr, "lensletd: --scene and --buttons need --sim\n");
    return kExitUsage;
  }
  // Per-category log thresholds, e.g. LENSLET_LOG_LEVELS=kms:debug (hal/log.h).
  if (const char* levels = std::getenv("LENSLET_LOG_LEVELS"); levels != nullptr) {
    if (lenslet::Status s = lenslet::hal::setLogThresholds(levels); !s) {
      std::fprintf(stderr, "lensletd: LENSLET_LOG_LEVELS: %s\n", s.error().message.c_str());
      return kExitConfigError;
    }
  }
  if (bench_live) {
    Result<UnitConfig> config = loadConfiguration(args);
    if (!config) {
      std::fprintf(stderr, "lensletd: %s\n", config.error().message.c_str());
      return kExitConfigError;
    }
    bench.config = std::move(*config);
    return runLiveBench(bench);
  }
  try {
    return runService(args);
  } catch (const std::exception& e) {
    logError("fatal: {}", e.what());
    SystemdNotifier().notify("STOPPING=1");
    return kExitInternalError;
  }
}

// lensletd --bench-live: the live path end to end, on wall-clock time. A
// recorded Kinect v2 frame (depth, IR and colour of rgbd/kinect2-overhead,
// encoded to raw depth packets and a 1920x1080 JPEG) is streamed by the
// Kinect v2 test double at the USB boundary at 30 frames a second, into
// the real driver (hal/kinect2 Kinect2Camera: stream parsers, depth decoder,
// JPEG decoder, registration on its decode thread), the real service
// (firmware/Service: event loop, render worker with the fixed pool, panel
// presenter) and the simulated display (sim/hal SimDisplay: the Display base
// class's flip pacing, flips at a 60 Hz vblank on the steady clock, the
// panel copied at each commit as a KMS dumb buffer would be). The KMS code
// over a fake DRM device is not used: the fake completes flips only when a
// test tells it to.
//
// Each frame is followed by its sequence (firmware/live_ledger.h): arrival
// at the USB boundary (the double's frame observer), decode (the camera's
// on_decoded probe), render (Service::on_rendered) and scanout (the flip
// that showed it, Service::on_presented).

#include "firmware/live_bench.h"

#include <algorithm>
#include <array>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <time.h>

#include "firmware/exit_codes.h"
#include "firmware/live_ledger.h"
#include "firmware/notifier.h"
#include "firmware/service.h"
#include "hal/clock.h"
#include "hal/kinect2/kinect2_camera.h"
#include "hal/log.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/core/cpu_features.h"
#include "pipeline/core/shipped_files.h"
#include "pipeline/optics/display_geometry.h"
#include "sim/hal/sim_display.h"
#include "sim/kinect2_usb_double/kinect2_usb_double.h"
#include "sim/kinect2_usb_double/recorded_session.h"

namespace lenslet::firmware {
namespace {

namespace k2sim = sim::kinect2_usb_double;

constexpr double kCameraPeriodMs = 1000.0 / 30.0;
// After the window, frames still on their way get this long to be shown.
constexpr int64_t kTailNs = hal::kNsPerSecond;

class SilentNotifier final : public Notifier {
 public:
  void notify(std::string_view) override {}
  std::optional<int64_t> watchdogIntervalNs() const override { return std::nullopt; }
};

int64_t threadCpuNs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<int64_t>(t.tv_sec) * hal::kNsPerSecond + t.tv_nsec;
}

// CPU time over the window, sampled by a callback once per event (a frame,
// a flip): a thread's own clock when it runs on that thread, or the whole
// process's. Each sampler spans its own first to last sample, so its rate
// (cores) is what is compared, not its total.
struct CpuSampler {
  std::optional<int64_t> first_cpu_ns, first_wall_ns;
  int64_t last_cpu_ns = 0, last_wall_ns = 0;
  uint64_t events = 0;  // after the first sample
  void sample(int64_t now_ns, int64_t begin_ns, int64_t end_ns, int64_t cpu_ns) {
    if (now_ns < begin_ns || now_ns >= end_ns) {
      return;
    }
    if (!first_cpu_ns) {
      first_cpu_ns = cpu_ns;
      first_wall_ns = now_ns;
      return;
    }
    last_cpu_ns = cpu_ns;
    last_wall_ns = now_ns;
    ++events;
  }
  double cores() const {
    return events > 0 ? static_cast<double>(last_cpu_ns - *first_cpu_ns) /
                            static_cast<double>(last_wall_ns - *first_wall_ns)
                      : 0;
  }
  double msPerEvent() const {
    return events > 0 ? static_cast<double>(last_cpu_ns - *first_cpu_ns) / 1e6 /
                            static_cast<double>(events)
                      : 0;
  }
};

double medianOf(std::vector<double> v) {
  if (v.empty()) {
    return 0;
  }
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int64_t processCpuNs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<int64_t>(t.tv_sec) * hal::kNsPerSecond + t.tv_nsec;
}

std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  double one = 0, five = 0, fifteen = 0;
  in >> one >> five >> fifteen;
  return fmt::format("{:.2f} {:.2f} {:.2f}", one, five, fifteen);
}

// The recorded frame as the double's content.
Result<k2sim::Kinect2Content> sessionContent(const std::string& dir) {
  Result<cv::Mat> depth = readImageFile(dir + "/depth_0_mm.png", "depth image");
  Result<cv::Mat> ir = readImageFile(dir + "/ir_0.png", "IR image");
  Result<cv::Mat> colour = readImageFile(dir + "/color_0.png", "colour image");
  for (const Result<cv::Mat>* r : {&depth, &ir, &colour}) {
    if (!*r) {
      return r->error();
    }
  }
  if (depth->type() != CV_16UC1) {
    return Error::configuration(dir + "/depth_0_mm.png: not a 16-bit depth image in mm");
  }
  cv::Mat depth_mm;
  depth->convertTo(depth_mm, CV_32FC1);
  return k2sim::recordedSessionContent(depth_mm, *ir, *colour, kCameraPeriodMs);
}

const char* tracerName(Tracer t) {
  return t == Tracer::Embree ? "tracer embree" : "tracer heightfield";
}

}  // namespace

int runLiveBench(const LiveBenchOptions& o) {
  const auto reportError = [](const std::string& message) {
    fmt::print(stderr, "lensletd --bench-live: {}\n", message);
  };
  const UnitConfig* config = &o.config;
  std::string dir = o.frame_dir;
  if (dir.empty()) {
    const auto shipped = findShipped(ShippedKind::Rgbd, "kinect2-overhead");
    if (!shipped) {
      reportError("the recorded frame rgbd/kinect2-overhead is not installed; give --frame DIR");
      return kExitConfigError;
    }
    dir = shipped->string();
  }
  Result<k2sim::Kinect2Content> content = sessionContent(dir);
  if (!content) {
    reportError(content.error().message);
    return kExitConfigError;
  }
  // The service's own lines (modes, counters) would drown the result.
  (void)hal::setLogThresholds("*:warning");

  hal::SteadyClock clock;
  std::mutex mutex;  // the ledger: the double's and the camera's threads report too
  LiveLedger ledger(kCameraPeriodMs);
  auto usb = std::make_shared<k2sim::Kinect2UsbDouble>(std::move(content).value());
  // Per-thread CPU, for what the stages would need on an idle machine.
  CpuSampler usb_cpu, decode_cpu, loop_cpu, process_cpu;
  std::array<std::vector<double>, 3> decode_stage_cpu_ms;  // depth, colour, registration
  uint64_t rendered_in_window = 0;
  int64_t begin_ns = 0, end_ns = 0;  // set before the service runs
  usb->setFrameObserver([&](uint32_t frame) {
    const int64_t now = clock.nowNs();
    const std::lock_guard lock(mutex);
    ledger.arrived(frame, now);
    usb_cpu.sample(now, begin_ns, end_ns, threadCpuNs());
    process_cpu.sample(now, begin_ns, end_ns, processCpuNs());
  });
  hal::kinect2::Kinect2CameraOptions camera_options;  // the default filters: both on
  camera_options.on_decoded = [&](const hal::kinect2::Kinect2DecodeTimes& t) {
    const int64_t now = clock.nowNs();
    const auto ms = [](int64_t ns) { return static_cast<double>(ns) / 1e6; };
    const std::lock_guard lock(mutex);
    ledger.decoded(t.sequence, now, {ms(t.depth_ns), ms(t.colour_ns), ms(t.register_ns)});
    decode_cpu.sample(now, begin_ns, end_ns, threadCpuNs());
    if (now >= begin_ns && now < end_ns) {
      for (auto [stage, ns] : {std::pair{0, t.depth_cpu_ns}, std::pair{1, t.colour_cpu_ns},
                               std::pair{2, t.register_cpu_ns}}) {
        decode_stage_cpu_ms[stage].push_back(ms(ns));
      }
    }
  };
  auto camera = std::make_unique<hal::kinect2::Kinect2Camera>(clock, usb, camera_options);
  hal::kinect2::Kinect2Camera* kinect = camera.get();
  sim::SimDisplayOptions display_options;
  display_options.width = config->display.panel_width_px;
  display_options.height = config->display.panel_height_px;
  auto display = std::make_unique<sim::SimDisplay>(clock, display_options);
  sim::SimDisplay* panel = display.get();

  SilentNotifier notifier;
  ServiceOptions service_options;
  service_options.observer_sees_panels = false;  // only sequences and flip times are needed
  Service service(*config, clock, std::move(camera), std::move(display), nullptr, notifier, nullptr,
                  service_options);
  const int64_t start_ns = clock.nowNs();
  const auto seconds_ns = [](double s) { return static_cast<int64_t>(s * 1e9); };
  {
    const std::lock_guard lock(mutex);
    begin_ns = start_ns + seconds_ns(o.warm_up_seconds);
    end_ns = begin_ns + seconds_ns(o.seconds);
  }
  service.on_rendered = [&](const RenderedEia& r) {
    const int64_t now = clock.nowNs();
    const std::lock_guard lock(mutex);
    ledger.rendered(r.camera_sequence, now, r.result.timings.total_ms);
    rendered_in_window += now >= begin_ns && now < end_ns ? 1 : 0;
  };
  service.on_presented = [&](const PresentedFrame& f) {
    const int64_t now = clock.nowNs();
    const std::lock_guard lock(mutex);
    loop_cpu.sample(now, begin_ns, end_ns, threadCpuNs());
    if (f.new_eia) {
      ledger.shown(f.camera_sequence, f.timestamp_ns);
    }
    if (now >= end_ns + kTailNs) {
      service.requestStop();
    }
  };
  const int code = service.run();
  if (code != 0) {
    reportError(fmt::format("the service stopped with exit code {}", code));
    return code;
  }
  LiveSummary summary;
  {
    const std::lock_guard lock(mutex);
    summary = ledger.summarize(begin_ns, end_ns);
  }
  const hal::CameraStats camera_stats = kinect->stats();
  const hal::kinect2::Kinect2CameraStats kinect_stats = kinect->kinect2Stats();
  const hal::DisplayStats& display_stats = panel->stats();
  // The render worker, its pool and Embree's threads: the rest of the process.
  const double render_cores =
      process_cpu.cores() - usb_cpu.cores() - decode_cpu.cores() - loop_cpu.cores();
  const double rendered_per_s =
      summary.seconds > 0 ? static_cast<double>(rendered_in_window) / summary.seconds : 0;
  const double render_ms_per_frame = rendered_per_s > 0 ? 1e3 * render_cores / rendered_per_s : 0;
  const double loop_ms_per_frame = summary.fps > 0 ? 1e3 * loop_cpu.cores() / summary.fps : 0;
  const double per_frame_ms =
      usb_cpu.msPerEvent() + decode_cpu.msPerEvent() + render_ms_per_frame + loop_ms_per_frame;
  const DisplayGeometry geometry(config->display);
  fmt::print("# recorded frame {} (Kinect v2 USB double, {:.1f} fps), panel {}x{}, EIA {}x{}, {}\n",
             dir, 1000.0 / kCameraPeriodMs, config->display.panel_width_px,
             config->display.panel_height_px, geometry.eiaWidth(), geometry.eiaHeight(),
             tracerName(config->render.tracer));
  fmt::print("# cpu {}, {} threads online, load average {}\n", cpuModelName(),
             std::thread::hardware_concurrency(), loadAverage());
  fmt::print("# window {:.1f} s after {:.1f} s of warm-up; this process used {:.2f} cores in it\n",
             summary.seconds, o.warm_up_seconds, process_cpu.cores());
  fmt::print(
      "# whole run: usb frames {}, raw depth replaced before decode {}, decode errors {}, "
      "camera mailbox replaced {}, display queue replaced {}, flips {}\n",
      kinect_stats.depth_frames, kinect_stats.depth_replaced, kinect_stats.decode_errors,
      camera_stats.dropped_in_mailbox, display_stats.replaced, display_stats.flips);
  // CPU time per frame on each thread: what an idle machine would need. At
  // 30 fps the camera's decode thread has 33 ms of one core for a frame,
  // and all of them together 2 cores' 66 ms.
  fmt::print(
      "cpu_ms_per_frame usb={:.2f} decode={:.2f} (depth {:.2f} colour {:.2f} register {:.2f}) "
      "render={:.2f} present={:.2f} total={:.2f} cores_at_30fps={:.2f}\n",
      usb_cpu.msPerEvent(), decode_cpu.msPerEvent(), medianOf(decode_stage_cpu_ms[0]),
      medianOf(decode_stage_cpu_ms[1]), medianOf(decode_stage_cpu_ms[2]), render_ms_per_frame,
      loop_ms_per_frame, per_frame_ms, per_frame_ms * 30.0 / 1000.0);
  fmt::print("{}\n", liveLine(summary));
  return kExitOk;
}

}  // namespace lenslet::firmware

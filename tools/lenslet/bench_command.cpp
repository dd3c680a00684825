// lenslet bench: per-stage time of the polygon EIA for one Kinect v2-sized
// frame (512 x 424 depth, 1920 x 1080 colour), plus the point-cloud EIA and
// the CIIR, as medians over repeated frames. Both tracers (Embree and the
// height field) render the same frame, mesh and rays, interleaved frame by
// frame, at the configured array and at a full-panel one, so that their
// ratio is measured under the same load.

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/core/cpu_features.h"
#include "pipeline/core/shipped_files.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/render/frame_renderer.h"
#include "tools/lenslet/commands.h"
#include "tools/lenslet/tool_support.h"

namespace lenslet::tool {

namespace {

struct BenchOptions {
  std::string config;
  int frames = 30;
  std::string frame_dir;       // empty: the shipped rgbd/kinect2-overhead
  int full_panel_frames = -1;  // -1: frames / 3 (at least 1); 0: skip the full panel
  bool embree_isas = false;    // also time Embree under every kernel family of this CPU
};

// The largest 5 mm lens array on the 3840 x 2160 panel of 0.1796 mm pixels
// (689.7 x 387.9 mm): 137 x 77 lenses, a 3815 x 2144 px EIA at the exact
// pitch ratio. 138 x 78 (issue 12's figure) would need 3842 x 2172 px and
// does not fit.
constexpr int kFullPanelLensesX = 137;
constexpr int kFullPanelLensesY = 77;

// Threads of this process (the pool's, Embree's TBB workers, the caller).
int threadCount() {
  int n = 0;
  for ([[maybe_unused]] const auto& entry :
       std::filesystem::directory_iterator("/proc/self/task")) {
    ++n;
  }
  return n;
}

// Resident memory of this process now, in kB (0 if /proc is not readable).
long residentKb() {
  std::ifstream in("/proc/self/statm");
  long pages = 0, resident = 0;
  in >> pages >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

std::string describeDirs(ShippedKind kind) {
  std::string out;
  for (const auto& d : shippedDirs(kind)) {
    out += (out.empty() ? "" : ", ") + d.string();
  }
  return out.empty() ? "no shipped folder exists" : out;
}

// FNV-1a over the EIA's bytes: equal EIAs print equal checksums.
uint64_t checksum(const cv::Mat& image) {
  uint64_t h = 1469598103934665603ull;
  for (int y = 0; y < image.rows; ++y) {
    const uint8_t* row = image.ptr<uint8_t>(y);
    for (size_t x = 0; x < image.cols * image.elemSize(); ++x) {
      h = (h ^ row[x]) * 1099511628211ull;
    }
  }
  return h;
}

const char* tracerName(Tracer t) {
  return t == Tracer::Embree ? "embree" : "heightfield";
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int runBench(const BenchOptions& o) {
  const std::string cmd = "bench";
  auto config = loadConfigOrDefaults(o.config);
  if (!config) {
    reportError(cmd, config.error().message);
    return kExitFailure;
  }
  const UnitConfig& cfg = *config;
  std::string dir = o.frame_dir;
  if (dir.empty()) {
    const auto shipped = findShipped(ShippedKind::Rgbd, "kinect2-overhead");
    if (!shipped) {
      reportError(cmd, "the benchmark frame rgbd/kinect2-overhead is not installed (looked in: " +
                           describeDirs(ShippedKind::Rgbd) + "); give --frame DIR");
      return kExitFailure;
    }
    dir = shipped->string();
  }
  const auto camera_file = findShipped(ShippedKind::Cameras, "kinect2-overhead.toml");
  if (!camera_file) {
    reportError(cmd, "the camera file kinect2-overhead.toml is not installed (looked in: " +
                         describeDirs(ShippedKind::Cameras) + ")");
    return kExitFailure;
  }
  auto camera = loadCameraFile(*camera_file);
  if (!camera) {
    reportError(cmd, camera.error().message);
    return kExitFailure;
  }
  auto frame = loadRgbdFrame(*camera, dir + "/depth_0_mm.png", 1000.0, dir + "/color_0.png");
  if (!frame) {
    reportError(cmd, frame.error().message);
    return kExitFailure;
  }
  // The frame's colour is registered to the depth grid; bring it to the
  // Kinect v2's 1920 x 1080 with matching intrinsics, so that shading samples
  // a full-resolution colour image as on the device.
  const double sx = 1920.0 / frame->color.cols, sy = 1080.0 / frame->color.rows;
  // OpenCV's own parallel loops would start a (TBB) worker thread for this
  // set-up resize and keep it; on the calling thread, the threads= counts
  // below are the renderers' alone.
  cv::setNumThreads(0);
  cv::resize(frame->color, frame->color, cv::Size(1920, 1080), 0, 0, cv::INTER_CUBIC);
  frame->camera.color = frame->camera.color.scaled(sx, sy);

  ThreadPool pool(cfg.render.threads);
  const double z_c = cfg.presets.at(static_cast<size_t>(cfg.start_preset)).depth_mm;

  // Both tracers on the same frame, interleaved (the order alternates).
  struct TracerRun {
    Tracer tracer;
    std::unique_ptr<FrameRenderer> renderer;
    std::map<std::string, std::vector<double>> stages;
    cv::Mat eia;
    long rss_min_kb = 0, rss_max_kb = 0;  // over the timed frames
    int threads = 0;                      // after its warm-up frame
  };
  // The height field's renderer is made and warmed up first, so that its
  // thread count is taken before any Embree device (and TBB worker) exists.
  auto makeRuns = [&](const DisplaySpec& display) {
    std::array<TracerRun, 2> runs;
    for (size_t k : {size_t{1}, size_t{0}}) {
      RenderSpec spec = cfg.render;
      spec.tracer = k == 0 ? Tracer::Embree : Tracer::HeightField;
      runs[k].tracer = spec.tracer;
      runs[k].renderer =
          std::make_unique<FrameRenderer>(display, cfg.mapping, cfg.mesh, spec, pool);
      // One warm-up frame: first-touch allocation is not what a stream pays.
      runs[k].renderer->render(*frame, ModelMethod::Polygon, z_c, runs[k].eia);
      runs[k].threads = threadCount();
    }
    return runs;
  };
  auto timeRuns = [&](std::array<TracerRun, 2>& runs, int frames) {
    for (int k = 0; k < frames; ++k) {
      for (size_t i = 0; i < 2; ++i) {
        TracerRun& run = runs[(i + static_cast<size_t>(k)) % 2];
        const FrameResult r = run.renderer->render(*frame, ModelMethod::Polygon, z_c, run.eia);
        run.stages["mapping"].push_back(r.timings.mapping_ms);
        run.stages["mesh"].push_back(r.timings.mesh_ms);
        run.stages["build"].push_back(r.timings.build_ms);
        run.stages["ray_pass"].push_back(r.timings.trace_ms);
        run.stages["shading"].push_back(r.timings.shade_ms);
        run.stages["frame"].push_back(r.timings.total_ms);
        const long rss = residentKb();
        run.rss_min_kb = run.rss_min_kb == 0 ? rss : std::min(run.rss_min_kb, rss);
        run.rss_max_kb = std::max(run.rss_max_kb, rss);
      }
    }
  };
  std::array<TracerRun, 2> runs = makeRuns(cfg.display);
  timeRuns(runs, o.frames);
  // The configured tracer's run gives the stage lines below.
  TracerRun& chosen = runs[cfg.render.tracer == Tracer::Embree ? 0 : 1];
  FrameRenderer& renderer = *chosen.renderer;
  cv::Mat& eia = chosen.eia;
  std::map<std::string, std::vector<double>> stages = chosen.stages;
  stages["bvh_build"] = runs[0].stages["build"];
  const std::vector<double> frame_ms = chosen.stages["frame"];
  cv::Mat points_eia;
  size_t triangles = 0, rays = 0;
  {
    const FrameResult r = renderer.render(*frame, ModelMethod::Polygon, z_c, eia);
    triangles = r.triangles;
    rays = r.render.rays_traced;
  }
  for (int k = 0; k < std::max(3, o.frames / 3); ++k) {
    const FrameResult r = renderer.render(*frame, ModelMethod::Points, z_c, points_eia);
    stages["point_cloud_eia"].push_back(r.timings.points_ms + r.timings.mesh_ms);
  }
  // The same frames with Embree's structure rebuilt every frame instead of
  // refitted, for the ratio below.
  std::vector<double> rebuild_ms, rebuild_ray_ms;
  {
    RenderSpec spec = cfg.render;
    spec.tracer = Tracer::Embree;
    FrameRenderer rebuilding(cfg.display, cfg.mapping, cfg.mesh, spec, pool, BuildQuality::Low);
    rebuilding.render(*frame, ModelMethod::Polygon, z_c, points_eia);
    for (int k = 0; k < std::max(3, o.frames / 3); ++k) {
      const FrameResult r = rebuilding.render(*frame, ModelMethod::Polygon, z_c, points_eia);
      rebuild_ms.push_back(r.timings.build_ms);
      rebuild_ray_ms.push_back(r.timings.trace_ms);
    }
  }
  const DisplayGeometry& display = renderer.display();
  for (int k = 0; k < std::max(3, o.frames / 3); ++k) {
    const auto t = std::chrono::steady_clock::now();
    const cv::Mat rec = reconstructCiir(eia, display, z_c, &pool);
    stages["ciir"].push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count());
  }

  // The full panel: 138 x 78 lenses at the exact pitch ratio.
  DisplaySpec full = cfg.display;
  full.lenses_x = kFullPanelLensesX;
  full.lenses_y = kFullPanelLensesY;
  full.pixels_per_lens = 0;
  full.eia_offset_x_px = full.eia_offset_y_px = -1;
  const int panel_frames =
      o.full_panel_frames < 0 ? std::max(1, o.frames / 3) : o.full_panel_frames;
  std::array<TracerRun, 2> panel_runs;
  if (panel_frames > 0) {
    panel_runs = makeRuns(full);
    timeRuns(panel_runs, panel_frames);
  }

  fmt::print("# frame {}, camera {}\n", dir, camera_file->string());
  fmt::print("# cpu {}\n", cpuModelName());
  fmt::print("# {} frames, {} threads, EIA {}x{}, {} triangles, {} rays traced of {}, tracer {}\n",
             o.frames, pool.threadCount(), display.eiaWidth(), display.eiaHeight(), triangles, rays,
             static_cast<size_t>(display.eiaWidth()) * display.eiaHeight(),
             tracerName(cfg.render.tracer));
  for (const char* name :
       {"mapping", "mesh", "bvh_build", "ray_pass", "shading", "point_cloud_eia", "ciir"}) {
    fmt::print("stage={} median_ms={:.2f}\n", name, median(stages[name]));
  }
  // Ratios measured in this run, so that they hold on any machine.
  fmt::print("ratio refit_vs_low_rebuild build={:.2f} ray_pass={:.2f}\n",
             median(stages["bvh_build"]) / median(rebuild_ms),
             median(stages["ray_pass"]) / median(rebuild_ray_ms));
  fmt::print(
      "ratio rays_traced_vs_pixels={:.3f}\n",
      static_cast<double>(rays) /
          static_cast<double>(static_cast<size_t>(display.eiaWidth()) * display.eiaHeight()));
  auto printRuns = [&](const char* what, std::array<TracerRun, 2>& rs, int frames) {
    for (TracerRun& run : rs) {
      fmt::print(
          "{}tracer={} frames={} mesh_ms={:.2f} build_ms={:.2f} ray_pass_ms={:.2f} "
          "shading_ms={:.2f} frame_ms={:.2f} eia={}x{} checksum={:016x} threads={} "
          "rss_kb_min={} rss_kb_max={}\n",
          what, tracerName(run.tracer), frames, median(run.stages["mesh"]),
          median(run.stages["build"]), median(run.stages["ray_pass"]),
          median(run.stages["shading"]), median(run.stages["frame"]), run.eia.cols, run.eia.rows,
          checksum(run.eia), run.threads, run.rss_min_kb, run.rss_max_kb);
    }
    fmt::print("{}ratio tracer_vs_embree ray_pass={:.3f} frame={:.3f}\n", what,
               median(rs[1].stages["ray_pass"]) / median(rs[0].stages["ray_pass"]),
               median(rs[1].stages["frame"]) / median(rs[0].stages["frame"]));
  };
  printRuns("", runs, o.frames);
  if (panel_frames > 0) {
    printRuns(fmt::format("full_panel lenses={}x{} ", kFullPanelLensesX, kFullPanelLensesY).c_str(),
              panel_runs, panel_frames);
  }
  const double f = median(frame_ms);
  fmt::print("frame_ms={:.2f} fps={:.1f}\n", f, 1000.0 / f);

  if (o.embree_isas) {
    // Embree's default (auto) and each family pinned, interleaved frame by
    // frame, so that the ratios hold under any load.
    std::vector<EmbreeIsa> isas = embreeIsasOfThisCpu();
    isas.insert(isas.begin(), EmbreeIsa::Auto);
    std::vector<std::unique_ptr<FrameRenderer>> renderers;
    std::vector<std::map<std::string, std::vector<double>>> times(isas.size());
    cv::Mat isa_eia;
    for (EmbreeIsa isa : isas) {
      RenderSpec spec = cfg.render;
      spec.tracer = Tracer::Embree;
      spec.embree_isa = isa;
      renderers.push_back(
          std::make_unique<FrameRenderer>(cfg.display, cfg.mapping, cfg.mesh, spec, pool));
      renderers.back()->render(*frame, ModelMethod::Polygon, z_c, isa_eia);
    }
    for (int k = 0; k < std::max(3, o.frames / 3); ++k) {
      for (size_t i = 0; i < isas.size(); ++i) {
        const size_t n = (i + static_cast<size_t>(k)) % isas.size();
        const FrameResult r = renderers[n]->render(*frame, ModelMethod::Polygon, z_c, isa_eia);
        times[n]["ray_pass"].push_back(r.timings.trace_ms);
        times[n]["frame"].push_back(r.timings.total_ms);
      }
    }
    for (size_t n = 0; n < isas.size(); ++n) {
      fmt::print(
          "embree_isa={} ray_pass_ms={:.2f} frame_ms={:.2f} ratio_to_auto ray_pass={:.3f} "
          "frame={:.3f}\n",
          embreeIsaName(isas[n]), median(times[n]["ray_pass"]), median(times[n]["frame"]),
          median(times[n]["ray_pass"]) / median(times[0]["ray_pass"]),
          median(times[n]["frame"]) / median(times[0]["frame"]));
    }
  }
  return kExitOk;
}

}  // namespace

Runner addBenchCommand(CLI::App& app) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* sub =
      app.add_subcommand("bench", "Time each stage of the polygon EIA for a Kinect v2-sized frame");
  sub->add_option("--config", o->config, "Unit configuration (TOML); built-in defaults if omitted")
      ->check(CLI::ExistingFile);
  sub->add_option("--frames", o->frames, "Frames to time (medians are reported)")
      ->check(CLI::Range(1, 10000));
  sub->add_option("--frame", o->frame_dir,
                  "Folder holding the Kinect v2 frame (depth_0_mm.png, color_0.png); "
                  "default: the shipped rgbd/kinect2-overhead")
      ->check(CLI::ExistingDirectory);
  sub->add_flag("--embree-isas", o->embree_isas,
                "Also time Embree under every kernel family this CPU offers, as ratios to auto");
  sub->add_option("--full-panel-frames", o->full_panel_frames,
                  "Frames to time for the full-panel (137 x 77 lenses) EIA, per tracer; "
                  "0 skips it; default: a third of --frames")
      ->check(CLI::Range(0, 1000));
  return [o] { return runBench(*o); };
}

}  // namespace lenslet::tool

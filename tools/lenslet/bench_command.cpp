// lenslet bench: per-stage time of the polygon EIA for one Kinect v2-sized
// frame (512 x 424 depth, 1920 x 1080 colour), plus the point-cloud EIA and
// the CIIR, as medians over repeated frames.

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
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
  std::string frame_dir;  // empty: the shipped rgbd/kinect2-overhead
};

std::string describeDirs(ShippedKind kind) {
  std::string out;
  for (const auto& d : shippedDirs(kind)) {
    out += (out.empty() ? "" : ", ") + d.string();
  }
  return out.empty() ? "no shipped folder exists" : out;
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
  cv::resize(frame->color, frame->color, cv::Size(1920, 1080), 0, 0, cv::INTER_CUBIC);
  frame->camera.color = frame->camera.color.scaled(sx, sy);

  ThreadPool pool(cfg.render.threads);
  FrameRenderer renderer(cfg.display, cfg.mapping, cfg.mesh, cfg.render, pool);
  const double z_c = cfg.presets.at(static_cast<size_t>(cfg.start_preset)).depth_mm;
  cv::Mat eia, points_eia;
  std::map<std::string, std::vector<double>> stages;
  std::vector<double> frame_ms;
  size_t triangles = 0, rays = 0;
  // One warm-up frame: first-touch allocation is not what a stream pays.
  renderer.render(*frame, ModelMethod::Polygon, z_c, eia);
  for (int k = 0; k < o.frames; ++k) {
    const FrameResult r = renderer.render(*frame, ModelMethod::Polygon, z_c, eia);
    stages["mapping"].push_back(r.timings.mapping_ms);
    stages["mesh"].push_back(r.timings.mesh_ms);
    stages["bvh_build"].push_back(r.timings.build_ms);
    stages["ray_pass"].push_back(r.timings.trace_ms);
    stages["shading"].push_back(r.timings.shade_ms);
    frame_ms.push_back(r.timings.total_ms);
    triangles = r.triangles;
    rays = r.render.rays_traced;
  }
  for (int k = 0; k < std::max(3, o.frames / 3); ++k) {
    const FrameResult r = renderer.render(*frame, ModelMethod::Points, z_c, points_eia);
    stages["point_cloud_eia"].push_back(r.timings.points_ms + r.timings.mesh_ms);
  }
  // The same frames with the structure rebuilt every frame instead of
  // refitted, for the ratio below.
  std::vector<double> rebuild_ms, rebuild_ray_ms;
  {
    FrameRenderer rebuilding(cfg.display, cfg.mapping, cfg.mesh, cfg.render, pool,
                             BuildQuality::Low);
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

  fmt::print("# frame {}, camera {}\n", dir, camera_file->string());
  fmt::print("# {} frames, {} threads, EIA {}x{}, {} triangles, {} rays traced of {}\n", o.frames,
             pool.threadCount(), display.eiaWidth(), display.eiaHeight(), triangles, rays,
             static_cast<size_t>(display.eiaWidth()) * display.eiaHeight());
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
  const double f = median(frame_ms);
  fmt::print("frame_ms={:.2f} fps={:.1f}\n", f, 1000.0 / f);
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
  return [o] { return runBench(*o); };
}

}  // namespace lenslet::tool

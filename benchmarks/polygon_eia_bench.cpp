// The polygon EIA's stages on one core, for the benchmark frame of
// `lenslet bench` (rgbd/kinect2-overhead, 840 x 840 EIA): the ray pass of
// each tracer (and of each build of the height-field tracer's loops), and the
// shading. One thread, so that CPU time (and `perf stat` instruction counts)
// measure the work rather than the machine's load.

#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/core/shipped_files.h"
#include "pipeline/render/frame_renderer.h"

namespace lenslet {
namespace {

struct BenchFrame {
  RgbdFrame frame;
  std::unique_ptr<ThreadPool> pool;
  std::unique_ptr<FrameRenderer> renderer;  // Embree, renders the mesh once
  cv::Mat eia;
};

// Built once: the frame, its mesh, and an Embree render of it.
BenchFrame* benchFrame() {
  static BenchFrame* f = [] {
    auto* out = new BenchFrame;
    const auto dir = findShipped(ShippedKind::Rgbd, "kinect2-overhead");
    const auto cam = findShipped(ShippedKind::Cameras, "kinect2-overhead.toml");
    if (!dir || !cam) {
      return static_cast<BenchFrame*>(nullptr);
    }
    auto camera = loadCameraFile(*cam);
    auto frame = loadRgbdFrame(*camera, dir->string() + "/depth_0_mm.png", 1000.0,
                               dir->string() + "/color_0.png");
    if (!camera || !frame) {
      return static_cast<BenchFrame*>(nullptr);
    }
    out->frame = *frame;
    // As in `lenslet bench`: the colour at the Kinect v2's 1920 x 1080.
    const double sx = 1920.0 / frame->color.cols, sy = 1080.0 / frame->color.rows;
    cv::resize(frame->color, out->frame.color, cv::Size(1920, 1080), 0, 0, cv::INTER_CUBIC);
    out->frame.camera.color = frame->camera.color.scaled(sx, sy);
    out->pool = std::make_unique<ThreadPool>(1);
    RenderSpec spec;
    spec.tracer = Tracer::Embree;
    out->renderer =
        std::make_unique<FrameRenderer>(DisplaySpec{}, MappingSpec{}, MeshSpec{}, spec, *out->pool);
    out->renderer->render(out->frame, ModelMethod::Polygon, 43.0, out->eia);
    return out;
  }();
  return f;
}

void rayPass(benchmark::State& state, Tracer which, TracerLoops loops) {
  BenchFrame* f = benchFrame();
  if (f == nullptr) {
    state.SkipWithError("rgbd/kinect2-overhead is not installed");
    return;
  }
  if (!tracerLoopsAvailable(loops)) {
    state.SkipWithError("these loops cannot run on this CPU");
    return;
  }
  const GridMesh& mesh = f->renderer->mesh();
  RayScene embree(1);
  HeightFieldTracer height(loops);
  const PacketTracer* tracer = &height;
  if (which == Tracer::Embree) {
    embree.setMesh(mesh);
    tracer = &embree;
  } else {
    height.setMesh(mesh);
  }
  PolygonEiaRenderer renderer(f->renderer->display(), RenderSpec{});
  size_t rays = 0;
  for (auto _ : state) {
    rays = renderer.trace(*tracer, mesh, *f->pool).rays_traced;
  }
  state.counters["rays"] = static_cast<double>(rays);
}

BENCHMARK_CAPTURE(rayPass, embree, Tracer::Embree, TracerLoops::Auto)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(rayPass, heightfield_baseline, Tracer::HeightField, TracerLoops::Baseline)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(rayPass, heightfield_avx2, Tracer::HeightField, TracerLoops::Avx2)
    ->Unit(benchmark::kMillisecond);

// The pyramid of the height-field tracer (its per-frame "build").
void heightFieldBuild(benchmark::State& state) {
  BenchFrame* f = benchFrame();
  if (f == nullptr) {
    state.SkipWithError("rgbd/kinect2-overhead is not installed");
    return;
  }
  HeightFieldTracer height;
  for (auto _ : state) {
    height.setMesh(f->renderer->mesh());
  }
}
BENCHMARK(heightFieldBuild)->Unit(benchmark::kMillisecond);

// A whole frame (mapping, mesh, build, rays, shading) with each tracer.
void wholeFrame(benchmark::State& state, Tracer which) {
  BenchFrame* f = benchFrame();
  if (f == nullptr) {
    state.SkipWithError("rgbd/kinect2-overhead is not installed");
    return;
  }
  RenderSpec spec;
  spec.tracer = which;
  FrameRenderer renderer(DisplaySpec{}, MappingSpec{}, MeshSpec{}, spec, *f->pool);
  cv::Mat eia;
  renderer.render(f->frame, ModelMethod::Polygon, 43.0, eia);
  FrameTimings sum;
  for (auto _ : state) {
    const FrameResult r = renderer.render(f->frame, ModelMethod::Polygon, 43.0, eia);
    sum.mapping_ms += r.timings.mapping_ms;
    sum.mesh_ms += r.timings.mesh_ms;
    sum.build_ms += r.timings.build_ms;
    sum.trace_ms += r.timings.trace_ms;
    sum.shade_ms += r.timings.shade_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["mapping_ms"] = sum.mapping_ms / n;
  state.counters["mesh_ms"] = sum.mesh_ms / n;
  state.counters["build_ms"] = sum.build_ms / n;
  state.counters["ray_ms"] = sum.trace_ms / n;
  state.counters["shade_ms"] = sum.shade_ms / n;
}
BENCHMARK_CAPTURE(wholeFrame, embree, Tracer::Embree)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(wholeFrame, heightfield, Tracer::HeightField)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lenslet

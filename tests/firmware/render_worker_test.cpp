// The render worker on its own thread: a result carries its job (id,
// preset, depth, method, camera frame), equals what the pipeline renders
// directly for the same frame (mirrored when asked), the newest job wins
// when jobs come faster than renders, and a frame the renderer refuses is
// reported without stopping the worker. No timing: the test waits on the
// worker's fd.

#include "firmware/render_worker.h"

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <poll.h>

#include "config/unit_config.h"
#include "firmware/unit_controls.h"
#include "pipeline/depth/temporal_depth_filter.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/render/frame_renderer.h"
#include "pipeline/render/thread_pool.h"
#include "tests/support/synthetic_frames.h"

namespace lenslet::firmware {
namespace {

// A 10 x 10 lens array renders quickly; the rest is the default unit.
UnitConfig smallUnit() {
  UnitConfig config;
  config.display.lenses_x = 10;
  config.display.lenses_y = 10;
  config.render.threads = 2;
  return config;
}

cv::Vec3b stripes(double x, double y) {
  return {static_cast<uint8_t>(static_cast<int>(x / 20.0 + 1000) % 2 ? 230 : 30),
          static_cast<uint8_t>(static_cast<int>(y / 30.0 + 1000) % 2 ? 200 : 60), 128};
}

RgbdFrame plane(double z_mm, uint64_t sequence) {
  RgbdFrame frame =
      testing::planeFrame(z_mm, stripes, testing::kinectLikeDepth(), testing::kinectLikeDepth());
  frame.sequence = sequence;
  frame.timestamp_ns = static_cast<int64_t>(sequence) * 33'000'000;
  return frame;
}

RenderJob job(uint64_t id, const RgbdFrame& frame, ModelMethod method = ModelMethod::Polygon,
              double depth_mm = 43.0, std::string preset_name = "middle") {
  RenderJob j;
  j.frame = frame;
  j.method = method;
  j.depth_mm = depth_mm;
  j.preset_name = std::move(preset_name);
  j.id = id;
  return j;
}

// Takes results as they come until the one for job `id`; `seen` collects the
// ids of every result taken.
RenderedEia waitFor(RenderWorker& worker, uint64_t id, std::vector<uint64_t>* seen = nullptr) {
  for (;;) {
    pollfd p{worker.eventFd(), POLLIN, 0};
    EXPECT_GE(::poll(&p, 1, -1), 0);
    if (auto result = worker.take()) {
      if (seen) {
        seen->push_back(result->id);
      }
      if (result->id == id) {
        return std::move(*result);
      }
    }
  }
}

// What the pipeline renders for the first frame of a stream, without the
// worker: a fresh depth filter and no previous mapping.
cv::Mat directRender(const UnitConfig& config, const RgbdFrame& frame, ModelMethod method,
                     double depth_mm) {
  ThreadPool pool(config.render.threads);
  FrameRenderer renderer(config.display, config.mapping, config.mesh, config.render, pool);
  TemporalDepthFilter filter(config.depth_filter);
  RgbdFrame filtered = frame;
  filtered.depth_mm = filter.apply(frame.depth_mm);
  cv::Mat eia;
  renderer.render(filtered, method, depth_mm, eia);
  return eia;
}

TEST(FirmwareRenderWorker, TheResultCarriesItsJob) {
  const UnitConfig config = smallUnit();
  RenderWorker worker(config);
  worker.submit(job(7, plane(1000.0, 42), ModelMethod::Points, 53.0, "far"));
  const RenderedEia r = waitFor(worker, 7);
  EXPECT_FALSE(r.error.has_value()) << r.error.value_or("");
  EXPECT_EQ(r.preset_name, "far");
  EXPECT_EQ(r.depth_mm, 53.0);
  EXPECT_EQ(r.method, ModelMethod::Points);
  EXPECT_EQ(r.camera_sequence, 42u);
  EXPECT_EQ(r.camera_timestamp_ns, 42 * 33'000'000);
  const DisplayGeometry geometry(config.display);
  EXPECT_EQ(r.eia.cols, geometry.eiaWidth());
  EXPECT_EQ(r.eia.rows, geometry.eiaHeight());
  EXPECT_EQ(r.eia.type(), CV_8UC3);
  EXPECT_TRUE(r.result.had_depth);
  EXPECT_FALSE(worker.busy());
}

TEST(FirmwareRenderWorker, ResultsMatchADirectPipelineRender) {
  const UnitConfig config = smallUnit();
  const RgbdFrame frame = plane(1000.0, 1);
  for (ModelMethod method : {ModelMethod::Polygon, ModelMethod::Points}) {
    SCOPED_TRACE(methodName(method));
    RenderWorker worker(config);
    worker.submit(job(1, frame, method, 40.0));
    const RenderedEia r = waitFor(worker, 1);
    ASSERT_FALSE(r.error.has_value()) << *r.error;
    const cv::Mat direct = directRender(config, frame, method, 40.0);
    ASSERT_EQ(r.eia.size(), direct.size());
    EXPECT_EQ(cv::norm(r.eia, direct, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(direct, cv::NORM_L1), 0.0);  // a picture, not a blank EIA
  }
}

TEST(FirmwareRenderWorker, AMirroredJobIsTheDirectRenderFlipped) {
  const UnitConfig config = smallUnit();
  const RgbdFrame frame = plane(1000.0, 1);
  RenderWorker worker(config);
  RenderJob mirrored = job(1, frame);
  mirrored.mirror = true;
  worker.submit(std::move(mirrored));
  const RenderedEia r = waitFor(worker, 1);
  ASSERT_FALSE(r.error.has_value()) << *r.error;
  cv::Mat expected;
  cv::flip(directRender(config, frame, ModelMethod::Polygon, 43.0), expected, 1);
  EXPECT_EQ(cv::norm(r.eia, expected, cv::NORM_INF), 0.0);
  // The stripes make the picture asymmetric: the flip is visible.
  EXPECT_GT(cv::norm(r.eia, directRender(config, frame, ModelMethod::Polygon, 43.0), cv::NORM_L1),
            0.0);
}

TEST(FirmwareRenderWorker, TheNewestJobWins) {
  const UnitConfig config = smallUnit();
  RenderWorker worker(config);
  for (uint64_t id = 1; id <= 3; ++id) {
    worker.submit(job(id, plane(900.0 + 50.0 * static_cast<double>(id), id)));
  }
  std::vector<uint64_t> seen;
  const RenderedEia last = waitFor(worker, 3, &seen);
  // Every job was either rendered or replaced by a newer one before it
  // started; what came out came in order and ends with the newest.
  const RenderWorkerStats stats = worker.stats();
  EXPECT_EQ(stats.rendered + stats.replaced, 3u);
  EXPECT_EQ(stats.failed, 0u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 3u);
  EXPECT_LE(seen.size(), stats.rendered);
  EXPECT_EQ(last.camera_sequence, 3u);
  EXPECT_FALSE(worker.busy());
}

TEST(FirmwareRenderWorker, ARefusedFrameIsReportedAndTheWorkerGoesOn) {
  const UnitConfig config = smallUnit();
  RenderWorker worker(config);
  RgbdFrame broken = plane(1000.0, 1);
  cv::resize(broken.depth_mm, broken.depth_mm, {}, 0.5, 0.5,
             cv::INTER_NEAREST);  // not the model's size
  worker.submit(job(1, broken));
  const RenderedEia failed = waitFor(worker, 1);
  ASSERT_TRUE(failed.error.has_value());
  EXPECT_NE(failed.error->find("depth image does not match"), std::string::npos) << *failed.error;
  EXPECT_TRUE(failed.eia.empty());
  EXPECT_EQ(failed.preset_name, "middle");

  worker.submit(job(2, plane(1000.0, 2)));
  const RenderedEia good = waitFor(worker, 2);
  EXPECT_FALSE(good.error.has_value());
  EXPECT_FALSE(good.eia.empty());
  EXPECT_EQ(worker.stats().failed, 1u);
  EXPECT_EQ(worker.stats().rendered, 1u);
}

}  // namespace
}  // namespace lenslet::firmware

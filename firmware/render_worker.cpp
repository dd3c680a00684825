#include "firmware/render_worker.h"

#include <exception>
#include <stdexcept>
#include <utility>

#include <opencv2/core.hpp>

#include "pipeline/depth/temporal_depth_filter.h"
#include "pipeline/render/thread_pool.h"

namespace lenslet::firmware {
namespace {

struct Renderer {
  explicit Renderer(const UnitConfig& config)
      : pool(config.render.threads),
        frame(config.display, config.mapping, config.mesh, config.render, pool),
        depth_filter(config.depth_filter) {}
  ThreadPool pool;
  FrameRenderer frame;
  std::optional<DisplayMapping> previous;
  TemporalDepthFilter depth_filter;  // the stream's history; new with a new configuration
};

}  // namespace

RenderWorker::RenderWorker(const UnitConfig& config) {
  auto fd = hal::makeEventFd();
  if (!fd) {
    throw std::runtime_error("render worker: " + fd.error().message);
  }
  ready_fd_ = std::move(*fd);
  pending_config_ = config;
  thread_ = std::jthread([this](std::stop_token stop) { run(std::move(stop)); });
}

RenderWorker::~RenderWorker() {
  thread_.request_stop();
  wake_.notify_all();
}

void RenderWorker::submit(RenderJob job) {
  {
    const std::lock_guard lock(mutex_);
    if (pending_) {
      ++stats_.replaced;
    }
    pending_ = std::move(job);
  }
  wake_.notify_all();
}

std::optional<RenderedEia> RenderWorker::take() {
  const std::lock_guard lock(mutex_);
  hal::drainEventFd(ready_fd_.get());
  return std::exchange(result_, std::nullopt);
}

bool RenderWorker::busy() const {
  const std::lock_guard lock(mutex_);
  return running_job_ || pending_.has_value() || result_.has_value();
}

void RenderWorker::reconfigure(const UnitConfig& config) {
  const std::lock_guard lock(mutex_);
  pending_config_ = config;
}

RenderWorkerStats RenderWorker::stats() const {
  const std::lock_guard lock(mutex_);
  return stats_;
}

void RenderWorker::run(std::stop_token stop) {
  std::unique_ptr<Renderer> renderer;
  for (;;) {
    RenderJob job;
    std::optional<UnitConfig> config;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, stop, [&] { return pending_.has_value(); });
      if (stop.stop_requested()) {
        return;
      }
      job = std::move(*pending_);
      pending_.reset();
      config = std::exchange(pending_config_, std::nullopt);
      running_job_ = true;
    }
    RenderedEia out;
    out.id = job.id;
    out.camera_sequence = job.frame.sequence;
    out.camera_timestamp_ns = job.frame.timestamp_ns;
    out.depth_mm = job.depth_mm;
    out.preset_name = job.preset_name;
    out.method = job.method;
    try {
      if (config || !renderer) {
        renderer.reset();  // one Embree device at a time
        renderer = std::make_unique<Renderer>(config ? *config : UnitConfig{});
      }
      // The job's frame may be shared (the camera's mailbox): filter a copy.
      RgbdFrame frame = job.frame;
      frame.depth_mm = renderer->depth_filter.apply(job.frame.depth_mm);
      out.result =
          renderer->frame.render(frame, job.method, job.depth_mm, out.eia, renderer->previous);
      renderer->previous = out.result.mapping;
      if (job.mirror) {
        cv::flip(out.eia, out.eia, 1);  // lens order and each elemental image: x -> -x
      }
    } catch (const std::exception& e) {
      out.error = e.what();
      out.eia.release();
    }
    {
      const std::lock_guard lock(mutex_);
      running_job_ = false;
      ++(out.error ? stats_.failed : stats_.rendered);
      result_ = std::move(out);
      hal::signalEventFd(ready_fd_.get());
    }
  }
}

}  // namespace lenslet::firmware

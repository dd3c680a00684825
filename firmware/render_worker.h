#pragma once
// The render side of the service: one thread that takes the newest camera
// frame and turns it into an EIA with the FrameRenderer, whose fixed thread
// pool does the ray tracing. The hand-off is a one-slot mailbox each way:
// a job submitted while another waits replaces it (newest wins, counted),
// so a slow frame never queues latency; results are taken by the event loop
// through a pollable fd.
//
// Threads: submit(), take(), busy(), reconfigure() and eventFd() run on the
// event loop; the renderer, its pool and the Embree scene live on the
// worker thread only.

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <opencv2/core/mat.hpp>

#include "config/unit_config.h"
#include "hal/unique_fd.h"
#include "pipeline/camera/rgbd_frame.h"
#include "pipeline/render/frame_renderer.h"

namespace lenslet::firmware {

struct RenderJob {
  RgbdFrame frame;
  ModelMethod method = ModelMethod::Polygon;
  double depth_mm = 43.0;  // the preset's central plane
  std::string preset_name;
  bool mirror = false;  // show the subject as in a mirror
  uint64_t id = 0;      // the service's job number
};

struct RenderedEia {
  uint64_t id = 0;
  cv::Mat eia;  // CV_8UC3, the EIA's size
  FrameResult result;
  uint64_t camera_sequence = 0;
  int64_t camera_timestamp_ns = 0;
  double depth_mm = 0;
  std::string preset_name;  // the preset the job was rendered for
  ModelMethod method = ModelMethod::Polygon;
  std::optional<std::string> error;  // the renderer failed on this frame; eia is empty
};

struct RenderWorkerStats {
  uint64_t rendered = 0;
  uint64_t replaced = 0;  // jobs replaced before they started
  uint64_t failed = 0;
};

class RenderWorker {
 public:
  // Builds the renderer for `config` on the worker thread. Throws
  // std::runtime_error if the eventfd cannot be made (start-up failure).
  explicit RenderWorker(const UnitConfig& config);
  ~RenderWorker();  // finishes the job in progress, then joins

  RenderWorker(const RenderWorker&) = delete;
  RenderWorker& operator=(const RenderWorker&) = delete;

  void submit(RenderJob job);

  // Readable while a result waits.
  int eventFd() const { return ready_fd_.get(); }
  std::optional<RenderedEia> take();

  // A job is running or waiting, or a result is not yet taken.
  bool busy() const;

  // The next job renders with the new optics (SIGHUP).
  void reconfigure(const UnitConfig& config);

  RenderWorkerStats stats() const;

 private:
  void run(std::stop_token stop);

  hal::UniqueFd ready_fd_;
  mutable std::mutex mutex_;
  std::condition_variable_any wake_;
  std::optional<RenderJob> pending_;
  std::optional<UnitConfig> pending_config_;
  std::optional<RenderedEia> result_;
  bool running_job_ = false;
  RenderWorkerStats stats_;
  std::jthread thread_;  // last: starts after everything above exists
};

}  // namespace lenslet::firmware

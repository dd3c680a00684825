#pragma once
// The simulated display: a real Display backend whose "panel" is memory.
// Flips complete at vblank on the (simulated) clock, so the base class's
// pacing (one flip in flight, newest queued frame wins) runs exactly as on
// KMS. Keeps the frame on screen (lastFrame()), can write every Nth shown
// frame as a PNG, and can fail commits on purpose.
//
// Timing: setMode() at t0 sets the vblank phase; vblank k is at
// t0 + k / refresh_hz (rounded to the nanosecond). A commit at time t
// completes at the first vblank strictly after t: eventFd() (a timer on the
// clock) becomes readable then, and the FlipEvent carries that vblank's time.
//
// Modes: the configured one (default 3840x2160@60, preferred), plus
// 1920x1080@60 and 1280x720@60 unless they equal it.
//
// Faults: commit failures. failCommits(n) makes the next n commits fail;
// configured ones make the first `count` commits at or after `at_ms` (from
// construction) fail. How a failure shows: see display.h.
//
// PNG dump: with dump_every = N > 0, each Nth completed flip (the Nth, 2Nth,
// ...) writes dump_dir/frame_<sequence, 8 digits>.png. The write runs on the
// event loop inside takeFlip() (a diagnostic: it costs tens of ms at 4K). A
// failed write is counted (dumpFailures()) and does not affect the flip.
//
// Settings ([display.sim]):
//   width = 3840, height = 2160, refresh_hz = 60.0
//   dump_dir = "out/frames"      # relative to the settings file's folder
//   dump_every = 0               # 0: never
//   faults = [ { kind = "commit_failure", at_ms = 2000, count = 1 } ]

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/display.h"
#include "pipeline/core/result.h"

namespace lenslet::sim {

struct CommitFailure {
  int64_t at_ns = 0;  // from construction
  int count = 1;
};

struct SimDisplayOptions {
  int width = 3840;
  int height = 2160;
  double refresh_hz = 60.0;
  std::filesystem::path dump_dir;  // empty: no dump
  int dump_every = 0;              // 0: no dump
  std::vector<CommitFailure> commit_failures;
};

class SimDisplay final : public hal::Display {
 public:
  // Throws std::invalid_argument for bad options, std::runtime_error if the
  // dump folder or the timer cannot be created.
  explicit SimDisplay(hal::Clock& clock, SimDisplayOptions options = {});
  ~SimDisplay() override;

  // The "sim" display backend's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<hal::Display>> create(const hal::BackendContext& ctx);

  std::vector<hal::DisplayMode> modes() const override;
  int eventFd() const override { return timer_->fd(); }

  // The next `count` commits fail.
  // Runs on: event loop.
  void failCommits(int count) { fail_next_ += count; }

  // The frame on screen (empty before the first flip) and its sequence.
  // Runs on: event loop.
  const cv::Mat& lastFrame() const { return shown_; }
  std::optional<uint64_t> lastSequence() const { return shown_sequence_; }

  // The first vblank strictly after t_ns (needs a mode).
  // Runs on: event loop.
  int64_t nextVblankAfter(int64_t t_ns) const;

  // PNG dump counters.
  // Runs on: event loop.
  uint64_t dumpedFrames() const { return dumped_; }
  uint64_t dumpFailures() const { return dump_failures_; }
  const std::string& lastDumpError() const { return last_dump_error_; }

 protected:
  Status setModeDevice(const hal::DisplayMode& mode) override;
  Status commitDevice(const cv::Mat& panel_bgr, uint64_t sequence) override;
  std::optional<int64_t> takeCompletedFlipDevice() override;

 private:
  bool commitShouldFail(int64_t now_ns);
  void dump(const cv::Mat& frame, uint64_t sequence);

  hal::Clock& clock_;
  SimDisplayOptions options_;
  int64_t created_ns_;
  std::unique_ptr<hal::Timer> timer_;
  std::vector<int> failures_used_;
  int fail_next_ = 0;

  int64_t phase_ns_ = 0;  // vblank 0
  double period_ns_ = 0;
  bool in_flight_ = false;
  int64_t flip_at_ns_ = 0;
  cv::Mat committed_;
  uint64_t committed_sequence_ = 0;
  cv::Mat shown_;
  std::optional<uint64_t> shown_sequence_;
  uint64_t flips_ = 0;
  uint64_t dumped_ = 0;
  uint64_t dump_failures_ = 0;
  std::string last_dump_error_;
};

}  // namespace lenslet::sim

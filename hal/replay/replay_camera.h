#pragma once
// The "replay" camera: plays a recording folder (recording_reader.h) on its
// own thread through the same DepthCamera delivery path as a real camera.
//
// Timing (t0 = the clock at start(); ts_i = recorded timestamps; gap = the
// recording's mean frame interval, 1/30 s for a single frame, at least 1 ms):
//  - pace "recorded": frame i of loop k (k = 0, 1, ...) is delivered at
//    t0 + gap + (ts_i - ts_0) + k * span, span = ts_last - ts_0 + gap, on the
//    injected Clock (so it runs in lockstep on hal::SimulatedClock).
//  - pace "fast": each frame as soon as the consumer has taken the previous
//    one (nothing is dropped in the mailbox); the Clock is not waited on.
//  Either way a frame's timestamp is the time above, so intervals between
//  timestamps are the recorded ones.
// Sequences: frame i of loop k has seq_i + k * (seq_last - seq_0 + 1), so the
// first loop gives the recorded sequences and later loops continue them.
//
// Faults: a frame whose file is missing or corrupt ends the replay with
// Disconnected("<folder>/frames.csv:<line>: ..."), naming the file; nothing
// more is delivered until stop() and start(), which play from the start.
// Without loop, the end of the recording is Disconnected("end of recording
// <folder>").
//
// Settings ([camera.replay]):
//   folder = "recordings/visitor"  # relative to the settings file's folder
//   loop = true                    # start again after the last frame
//   pace = "recorded"              # "recorded" | "fast"
//   stall_timeout_ms = 300         # base-class stall detection, 1 .. 60000

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stop_token>
#include <thread>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/replay/recording_reader.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::replay {

enum class ReplayPace { Recorded, Fast };

struct ReplayOptions {
  bool loop = true;
  ReplayPace pace = ReplayPace::Recorded;
  CameraOptions camera;  // the base class's stall timeout
};

class ReplayCamera final : public DepthCamera {
 public:
  ReplayCamera(Clock& clock, RecordingReader recording, ReplayOptions options = {});
  ~ReplayCamera() override;

  // The "replay" camera backend's factory (settings above). Opens the
  // recording, so a missing or malformed folder is an Error here.
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<DepthCamera>> create(const BackendContext& ctx);

  // When frame i of loop k is due, from start(); and its sequence.
  // Runs on: any thread.
  int64_t offsetNs(uint64_t loop, size_t i) const;
  uint64_t sequenceOf(uint64_t loop, size_t i) const;

  const RecordingReader& recording() const { return recording_; }

 protected:
  Status startDevice() override;
  void stopDevice() override;

 private:
  void run(const std::stop_token& stop, std::unique_ptr<Clock::Waiter> waiter, int64_t t0);
  // Fast pace: until the consumer took the last frame; false if stopped.
  bool waitUntilTaken(const std::stop_token& stop) const;

  const RecordingReader recording_;
  const ReplayOptions options_;
  int64_t gap_ns_ = 0;
  int64_t span_ns_ = 0;
  uint64_t sequence_span_ = 0;
  std::jthread thread_;  // last: joined before the rest is destroyed
};

}  // namespace lenslet::hal::replay

#include "hal/replay/replay_camera.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <utility>

#include "hal/settings_reader.h"

namespace lenslet::hal::replay {
namespace {

constexpr int64_t kSingleFrameGapNs = kNsPerSecond / 30;
constexpr int64_t kMinGapNs = kNsPerMs;
// How often a fast replay looks whether the consumer took its frame.
constexpr auto kTakenPollInterval = std::chrono::microseconds(200);

}  // namespace

ReplayCamera::ReplayCamera(Clock& clock, RecordingReader recording, ReplayOptions options)
    : DepthCamera(clock, options.camera), recording_(std::move(recording)), options_(options) {
  const auto& e = recording_.entries();
  const int64_t duration = e.back().timestamp_ns - e.front().timestamp_ns;
  gap_ns_ = e.size() > 1 ? duration / static_cast<int64_t>(e.size() - 1) : kSingleFrameGapNs;
  gap_ns_ = std::max(gap_ns_, kMinGapNs);
  span_ns_ = duration + gap_ns_;
  // A recording whose sequences go backwards (a camera restarted) still
  // continues upwards across loops.
  uint64_t last = e.front().sequence;
  for (const RecordingEntry& entry : e) {
    last = std::max(last, entry.sequence);
  }
  sequence_span_ = last - e.front().sequence + 1;
}

ReplayCamera::~ReplayCamera() {
  stop();
}

Result<std::unique_ptr<DepthCamera>> ReplayCamera::create(const BackendContext& ctx) {
  SettingsReader reader(ctx);
  ReplayOptions options;
  std::string folder = "recordings/visitor";
  std::string pace = "recorded";
  int64_t stall_timeout_ms = options.camera.stall_timeout_ns / kNsPerMs;
  reader.text("folder", folder);
  reader.boolean("loop", options.loop);
  reader.oneOf("pace", {"recorded", "fast"}, pace);
  reader.integer("stall_timeout_ms", int64_t{1}, int64_t{60'000}, stall_timeout_ms);
  if (folder.empty()) {
    reader.fail("folder", "must name a recording folder");
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  options.pace = pace == "fast" ? ReplayPace::Fast : ReplayPace::Recorded;
  options.camera.stall_timeout_ns = stall_timeout_ms * kNsPerMs;
  std::filesystem::path path(folder);
  if (path.is_relative() && !ctx.base_dir.empty()) {
    path = ctx.base_dir / path;
  }
  Result<RecordingReader> recording = RecordingReader::open(path);
  if (!recording) {
    const std::string where =
        ctx.settings_path.empty() ? std::string("camera.replay") : ctx.settings_path;
    return recording.error().within(where + ".folder");
  }
  return std::unique_ptr<DepthCamera>(
      std::make_unique<ReplayCamera>(ctx.clock, std::move(recording).value(), options));
}

int64_t ReplayCamera::offsetNs(uint64_t loop, size_t i) const {
  const auto& e = recording_.entries();
  return gap_ns_ + (e.at(i).timestamp_ns - e.front().timestamp_ns) +
         static_cast<int64_t>(loop) * span_ns_;
}

uint64_t ReplayCamera::sequenceOf(uint64_t loop, size_t i) const {
  return recording_.entries().at(i).sequence + loop * sequence_span_;
}

Status ReplayCamera::startDevice() {
  const int64_t t0 = clock().nowNs();
  // As in SimCamera: created here so that a lockstep clock counts the thread
  // as busy before it runs. A fast replay never waits on the clock, so it
  // has no waiter (it would hold a lockstep clock still).
  std::unique_ptr<Clock::Waiter> waiter;
  if (options_.pace == ReplayPace::Recorded) {
    waiter = clock().createWaiter();
  }
  thread_ = std::jthread([this, t0, w = std::move(waiter)](std::stop_token stop) mutable {
    run(stop, std::move(w), t0);
  });
  return Ok{};
}

void ReplayCamera::stopDevice() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

bool ReplayCamera::waitUntilTaken(const std::stop_token& stop) const {
  while (!stop.stop_requested()) {
    const CameraStats s = stats();
    if (s.received <= s.delivered + s.dropped_in_mailbox) {
      return true;
    }
    std::this_thread::sleep_for(kTakenPollInterval);
  }
  return false;
}

void ReplayCamera::run(const std::stop_token& stop, std::unique_ptr<Clock::Waiter> waiter,
                       int64_t t0) {
  for (uint64_t loop = 0;; ++loop) {
    for (size_t i = 0; i < recording_.size(); ++i) {
      // Decoded before its time, so that the frame is on time.
      Result<RgbdFrame> frame = recording_.load(i);
      if (!frame) {
        notifyDisconnected(frame.error().message);
        return;
      }
      const int64_t due = t0 + offsetNs(loop, i);
      if (waiter) {
        if (!waiter->sleepUntil(due, stop)) {
          return;
        }
      } else if (stop.stop_requested()) {
        return;
      }
      frame->timestamp_ns = due;
      frame->sequence = sequenceOf(loop, i);
      deliverFrame(std::move(frame).value());
      if (!waiter && !waitUntilTaken(stop)) {
        return;
      }
    }
    if (!options_.loop) {
      notifyDisconnected("end of recording " + recording_.folder().string());
      return;
    }
  }
}

}  // namespace lenslet::hal::replay

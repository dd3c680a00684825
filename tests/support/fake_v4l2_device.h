#pragma once
// A V4L2 node in memory, for the V4L2 camera's tests. It behaves like a
// driver at the ioctl boundary: formats and sizes to enumerate, S_FMT that
// rounds nothing, REQBUFS/QUERYBUF/mmap over its own storage, a FIFO of
// queued buffers that pushFrame() fills (oldest first) and DQBUF returns,
// and a poll fd (an eventfd) readable while a filled buffer waits.
// vanish() is an unplug: DQBUF and QBUF fail with ENODEV, open() with
// ENOENT, and the poll fd turns readable so that the reader notices.
//
// Threads: the camera's thread uses the V4l2Device side, the test the rest;
// everything is under one mutex.

#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "hal/unique_fd.h"
#include "hal/v4l2/v4l2_device.h"

namespace lenslet::test {

struct FakeFormat {
  hal::v4l2::FormatDesc desc;
  std::vector<hal::v4l2::FrameSizeRange> sizes;
};

class FakeV4l2Device final : public hal::v4l2::V4l2Device {
 public:
  FakeV4l2Device(std::string path, std::vector<FakeFormat> formats,
                 std::string card = "Fake camera");

  // --- test side ---
  // Fills the oldest queued buffer with `bytes` (truncated to the buffer's
  // size) stamped `timestamp_ns`; false (the frame is lost, the sequence
  // still advances, like a driver with no free buffer) if none is queued
  // or the node is not streaming.
  bool pushFrame(const std::vector<uint8_t>& bytes, int64_t timestamp_ns, bool error = false,
                 hal::v4l2::TimestampClock clock = hal::v4l2::TimestampClock::Monotonic);
  // A driver faster than its reader: from now on every buffer queued while
  // streaming (and every queued one at STREAMON) is filled at once with
  // `bytes`, stamped first_ns, first_ns + step_ns, ... on CLOCK_MONOTONIC.
  void refillOnQueue(std::vector<uint8_t> bytes, int64_t first_ns, int64_t step_ns);
  // S_PARM: refused as unsupported (no V4L2_CAP_TIMEPERFRAME), or granting
  // `granted_fps` instead of the rate asked for.
  void refuseFrameRate();
  void grantFrameRate(double granted_fps);
  void vanish();
  void reappear();
  // The next S_FMT answers this fourcc instead of the one asked for.
  void forceDriverFormat(uint32_t pixelformat);
  void setCaps(hal::v4l2::DeviceCaps caps);

  bool streaming() const;
  int opens() const;               // successful open() calls
  size_t queuedNow() const;        // buffers the driver holds, empty
  size_t filledNow() const;        // buffers filled, not yet dequeued
  uint64_t dequeuedTotal() const;  // DQBUF successes
  uint64_t requeuedTotal() const;  // QBUF of a buffer that had been dequeued
  uint32_t bufferCount() const;
  std::optional<hal::v4l2::PixFormat> currentFormat() const;
  double frameRate() const;

  // --- V4l2Device ---
  const std::string& path() const override { return path_; }
  Status open() override;
  void close() override;
  bool isOpen() const override;
  int pollFd() const override;
  Result<hal::v4l2::DeviceCaps> queryCapabilities() override;
  Result<std::vector<hal::v4l2::FormatDesc>> formats() override;
  Result<std::vector<hal::v4l2::FrameSizeRange>> frameSizes(uint32_t pixelformat) override;
  Result<hal::v4l2::PixFormat> format() override;
  Result<hal::v4l2::PixFormat> setFormat(const hal::v4l2::PixFormat& wanted) override;
  Result<std::optional<double>> setFrameRate(double fps) override;
  Result<uint32_t> requestBuffers(uint32_t count) override;
  Result<hal::v4l2::BufferPlacement> queryBuffer(uint32_t index) override;
  Result<const uint8_t*> map(const hal::v4l2::BufferPlacement& placement) override;
  void unmap(const uint8_t* data, uint32_t length) override;
  Status queueBuffer(uint32_t index) override;
  Result<std::optional<hal::v4l2::DequeuedBuffer>> dequeueBuffer() override;
  Status streamOn() override;
  Status streamOff() override;

 private:
  enum class Owner { App, Queued, Filled };
  struct Buffer {
    std::vector<uint8_t> storage;
    Owner owner = Owner::App;
    bool was_dequeued = false;
  };

  Error failure(const char* ioctl, int err) const;
  bool pushFrameLocked(const std::vector<uint8_t>& bytes, int64_t timestamp_ns, bool error,
                       hal::v4l2::TimestampClock clock);
  void refillLocked();
  void updateReadableLocked();

  const std::string path_;
  const std::vector<FakeFormat> formats_;
  hal::UniqueFd event_;

  mutable std::mutex mutex_;
  hal::v4l2::DeviceCaps caps_;
  bool open_ = false;
  bool gone_ = false;
  bool streaming_ = false;
  int opens_ = 0;
  std::optional<uint32_t> forced_format_;
  std::optional<hal::v4l2::PixFormat> format_;
  double fps_ = 0.0;
  bool refuse_rate_ = false;
  std::optional<double> granted_fps_;
  std::vector<Buffer> buffers_;
  std::deque<uint32_t> queued_;
  std::deque<hal::v4l2::DequeuedBuffer> filled_;
  uint32_t sequence_ = 0;
  uint64_t dequeued_total_ = 0;
  uint64_t requeued_total_ = 0;
  struct Refill {
    std::vector<uint8_t> bytes;
    int64_t next_ns = 0;
    int64_t step_ns = 0;
  };
  std::optional<Refill> refill_;
};

}  // namespace lenslet::test

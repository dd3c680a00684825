#pragma once
// One node streaming into mmap buffers: negotiate, request and map the
// buffers, queue them all, stream. takeNewest() hands the caller the newest
// ready buffer and queues the older ready ones again unread, so that a
// reader slower than the driver (a loaded CPU, an emulator) neither falls
// further behind nor loops on one node for ever; the caller queues the one
// it holds again with release(). stop() undoes everything and closes the
// node, so that start() can reopen it after the device came back.
//
// Threads: one owner at a time (see v4l2_device.h).

#include <cstdint>
#include <optional>
#include <vector>

#include "hal/v4l2/v4l2_device.h"
#include "hal/v4l2/v4l2_negotiation.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::v4l2 {

class V4l2Stream {
 public:
  static constexpr uint32_t kBufferCount = 4;

  V4l2Stream(V4l2Device& device, FormatRequest request);
  ~V4l2Stream();

  V4l2Stream(const V4l2Stream&) = delete;
  V4l2Stream& operator=(const V4l2Stream&) = delete;

  // Opens the node and streams. On an Error everything is undone.
  Status start();
  // Tolerates a node that is gone (errors ignored). No-op when stopped.
  void stop();
  bool streaming() const { return streaming_; }

  int pollFd() const { return device_.pollFd(); }
  const std::string& path() const { return device_.path(); }
  const PixFormat& format() const { return format_; }
  uint32_t bufferCount() const { return static_cast<uint32_t>(buffers_.size()); }

  // A dequeued buffer: the driver leaves `data` alone until release().
  struct Held {
    DequeuedBuffer buffer;  // bytesused clamped to the mapping
    const uint8_t* data = nullptr;
  };

  // Dequeues the ready buffers (at most bufferCount(), so that a driver
  // refilling as fast as we queue cannot keep us here), queues all but the
  // newest again unread (skipped()), and returns the newest. nullopt: none
  // was ready. An Error: the node failed (gone, or broken).
  Result<std::optional<Held>> takeNewest();
  // Queues a buffer from takeNewest() again.
  Status release(const Held& held);
  // Ready buffers queued again unread (over every start()): frames a slow
  // reader let go in favour of newer ones.
  uint64_t skipped() const { return skipped_; }

 private:
  struct Mapped {
    const uint8_t* data = nullptr;
    uint32_t length = 0;
  };

  V4l2Device& device_;
  FormatRequest request_;
  PixFormat format_;
  std::vector<Mapped> buffers_;
  bool streaming_ = false;
  uint64_t skipped_ = 0;
};

}  // namespace lenslet::hal::v4l2

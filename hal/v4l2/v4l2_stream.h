#pragma once
// One node streaming into mmap buffers: negotiate, request and map the
// buffers, queue them all, stream; each dequeued buffer is handed to the
// caller and queued again at once, so the driver never runs dry because of
// us. stop() undoes everything and closes the node, so that start() can
// reopen it after the device came back.
//
// Threads: one owner at a time (see v4l2_device.h).

#include <cstdint>
#include <functional>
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

  using Consumer = std::function<void(const DequeuedBuffer& buffer, const uint8_t* data)>;

  // Dequeues one ready buffer, passes it to `use`, and queues it again.
  // false: no buffer was ready. An Error: the node failed (gone, or broken).
  Result<bool> dequeueOne(const Consumer& use);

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
};

}  // namespace lenslet::hal::v4l2

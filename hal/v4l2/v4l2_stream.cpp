#include "hal/v4l2/v4l2_stream.h"

#include <cmath>
#include <string>
#include <utility>

#include "hal/v4l2/v4l2_log.h"

namespace lenslet::hal::v4l2 {

V4l2Stream::V4l2Stream(V4l2Device& device, FormatRequest request)
    : device_(device), request_(std::move(request)) {}

V4l2Stream::~V4l2Stream() {
  stop();
}

Status V4l2Stream::start() {
  if (streaming_) {
    return Ok{};
  }
  const auto fail = [this](Error error) -> Status {
    streaming_ = true;  // so that stop() undoes whatever was done
    stop();
    return error;
  };
  if (Status opened = device_.open(); !opened) {
    return opened.error();
  }
  Result<PixFormat> format = negotiateFormat(device_, request_);
  if (!format) {
    return fail(format.error());
  }
  format_ = *format;
  // Not errors: the node runs at its own pace, or at the rate it granted.
  if (!format_.fps) {
    hal::log(logV4l2(), LogLevel::Warning,
             "{}: the driver sets no frame rate (no VIDIOC_S_PARM); frames come at its own pace",
             device_.path());
  } else if (std::fabs(*format_.fps - request_.fps) > 0.01 * request_.fps) {
    hal::log(logV4l2(), LogLevel::Warning,
             "{}: asked for {:.2f} fps, the driver granted {:.2f} fps", device_.path(),
             request_.fps, *format_.fps);
  }
  Result<uint32_t> granted = device_.requestBuffers(kBufferCount);
  if (!granted) {
    return fail(granted.error());
  }
  if (*granted < 2) {
    return fail(Error::device(device_.path() + ": VIDIOC_REQBUFS: the driver granted " +
                              std::to_string(*granted) + " buffers, 2 at least are needed"));
  }
  for (uint32_t i = 0; i < *granted; ++i) {
    Result<BufferPlacement> placement = device_.queryBuffer(i);
    if (!placement) {
      return fail(placement.error());
    }
    Result<const uint8_t*> data = device_.map(*placement);
    if (!data) {
      return fail(data.error());
    }
    buffers_.push_back(Mapped{*data, placement->length});
  }
  for (uint32_t i = 0; i < buffers_.size(); ++i) {
    if (Status queued = device_.queueBuffer(i); !queued) {
      return fail(queued.error());
    }
  }
  if (Status on = device_.streamOn(); !on) {
    return fail(on.error());
  }
  streaming_ = true;
  return Ok{};
}

void V4l2Stream::stop() {
  if (!streaming_) {
    return;
  }
  streaming_ = false;
  if (device_.isOpen()) {
    (void)device_.streamOff();
  }
  for (const Mapped& m : buffers_) {
    device_.unmap(m.data, m.length);
  }
  if (!buffers_.empty() && device_.isOpen()) {
    (void)device_.requestBuffers(0);
  }
  buffers_.clear();
  device_.close();
}

Result<std::optional<V4l2Stream::Held>> V4l2Stream::takeNewest() {
  std::optional<Held> newest;
  for (size_t taken = 0; taken < buffers_.size(); ++taken) {
    Result<std::optional<DequeuedBuffer>> got = device_.dequeueBuffer();
    if (!got) {
      if (newest) {
        (void)release(*newest);
      }
      return got.error();
    }
    if (!got->has_value()) {
      break;
    }
    const DequeuedBuffer& buffer = **got;
    if (buffer.index >= buffers_.size()) {
      return Error::device(device_.path() + ": VIDIOC_DQBUF: buffer index " +
                           std::to_string(buffer.index) + " out of " +
                           std::to_string(buffers_.size()));
    }
    if (newest) {
      ++skipped_;
      if (Status queued = release(*newest); !queued) {
        return queued.error();
      }
    }
    const Mapped& mapped = buffers_[buffer.index];
    Held held{buffer, mapped.data};
    if (held.buffer.bytesused > mapped.length) {
      held.buffer.bytesused = mapped.length;  // never read past the mapping
    }
    newest = held;
  }
  return newest;
}

Status V4l2Stream::release(const Held& held) {
  return device_.queueBuffer(held.buffer.index);
}

}  // namespace lenslet::hal::v4l2

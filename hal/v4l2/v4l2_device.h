#pragma once
// The boundary between the V4L2 camera and the kernel: one video capture
// node, the handful of ioctls the camera uses, and its mmap'ed buffers.
// LinuxV4l2Device is the real one; tests use a fake.
//
// Every failure is an Error naming the node and the ioctl, with the errno
// text, e.g. "/dev/video2: VIDIOC_S_FMT: Device or resource busy".
//
// Threads: one owner at a time (the camera's thread while streaming, the
// event loop while starting); not thread-safe.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet::hal::v4l2 {

// A fourcc as V4L2 packs it: 'a' | 'b' << 8 | 'c' << 16 | 'd' << 24.
constexpr uint32_t fourcc(char a, char b, char c, char d) {
  return static_cast<uint32_t>(static_cast<unsigned char>(a)) |
         static_cast<uint32_t>(static_cast<unsigned char>(b)) << 8 |
         static_cast<uint32_t>(static_cast<unsigned char>(c)) << 16 |
         static_cast<uint32_t>(static_cast<unsigned char>(d)) << 24;
}

// "Z16 ", "YUYV", ... with trailing blanks removed ("Z16").
std::string fourccName(uint32_t code);

struct DeviceCaps {
  std::string driver;
  std::string card;
  std::string bus_info;
  bool video_capture = false;  // single-planar capture
  bool streaming = false;      // mmap/userptr streaming I/O
};

struct FormatDesc {
  uint32_t pixelformat = 0;
  std::string description;  // the driver's name for it
};

// One VIDIOC_ENUM_FRAMESIZES answer; a discrete size has min == max.
struct FrameSizeRange {
  uint32_t min_width = 0, max_width = 0, step_width = 1;
  uint32_t min_height = 0, max_height = 0, step_height = 1;

  bool contains(uint32_t width, uint32_t height) const;
};

struct PixFormat {
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t pixelformat = 0;
  uint32_t bytesperline = 0;  // 0 when asking: the driver decides
  uint32_t sizeimage = 0;
  // From negotiateFormat(): the frame rate the driver granted, nullopt if
  // the node sets none (no VIDIOC_S_PARM).
  std::optional<double> fps{};
};

// Which clock a buffer's timestamp is on (V4L2_BUF_FLAG_TIMESTAMP_*).
enum class TimestampClock {
  Monotonic,  // CLOCK_MONOTONIC, taken by the driver at capture
  Copy,       // copied from an output buffer (a loopback, a mem2mem device)
  Unknown,    // the driver does not say
};

struct BufferPlacement {
  uint32_t length = 0;  // bytes to map
  uint32_t offset = 0;  // mmap offset
};

struct DequeuedBuffer {
  uint32_t index = 0;
  uint32_t bytesused = 0;
  uint32_t sequence = 0;
  int64_t timestamp_ns = 0;  // the buffer's timestamp, on `clock`
  TimestampClock clock = TimestampClock::Monotonic;
  bool error = false;  // V4L2_BUF_FLAG_ERROR: the data may be corrupt
};

class V4l2Device {
 public:
  virtual ~V4l2Device() = default;

  // The node, e.g. "/dev/video0" (for messages).
  virtual const std::string& path() const = 0;

  // open() a node that is open is a no-op; close() unmaps nothing (call
  // unmap() first) and is a no-op when closed.
  virtual Status open() = 0;
  virtual void close() = 0;
  virtual bool isOpen() const = 0;

  // Readable (POLLIN) when a buffer can be dequeued; POLLERR when the node
  // failed. -1 when closed.
  virtual int pollFd() const = 0;

  virtual Result<DeviceCaps> queryCapabilities() = 0;     // VIDIOC_QUERYCAP
  virtual Result<std::vector<FormatDesc>> formats() = 0;  // VIDIOC_ENUM_FMT
  virtual Result<std::vector<FrameSizeRange>> frameSizes(
      uint32_t pixelformat) = 0;                              // VIDIOC_ENUM_FRAMESIZES
  virtual Result<PixFormat> format() = 0;                     // VIDIOC_G_FMT
  virtual Result<PixFormat> setFormat(const PixFormat&) = 0;  // VIDIOC_S_FMT: what the driver chose
  // VIDIOC_G_PARM, then VIDIOC_S_PARM: the frame rate the driver granted
  // (its timeperframe, read back), or nullopt when the node sets none (no
  // V4L2_CAP_TIMEPERFRAME, or G_PARM / S_PARM not supported).
  virtual Result<std::optional<double>> setFrameRate(double fps) = 0;

  // VIDIOC_REQBUFS with mmap memory: the count granted (0 frees them all).
  virtual Result<uint32_t> requestBuffers(uint32_t count) = 0;
  virtual Result<BufferPlacement> queryBuffer(uint32_t index) = 0;  // VIDIOC_QUERYBUF
  virtual Result<const uint8_t*> map(const BufferPlacement& placement) = 0;
  virtual void unmap(const uint8_t* data, uint32_t length) = 0;

  virtual Status queueBuffer(uint32_t index) = 0;  // VIDIOC_QBUF
  // VIDIOC_DQBUF, non-blocking: nullopt when no buffer is ready (EAGAIN).
  virtual Result<std::optional<DequeuedBuffer>> dequeueBuffer() = 0;
  virtual Status streamOn() = 0;   // VIDIOC_STREAMON
  virtual Status streamOff() = 0;  // VIDIOC_STREAMOFF (returns every buffer to us)
};

}  // namespace lenslet::hal::v4l2

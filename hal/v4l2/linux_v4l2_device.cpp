#include "hal/v4l2/linux_v4l2_device.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

namespace lenslet::hal::v4l2 {
namespace {

std::string fromBytes(const unsigned char* text, size_t size) {
  const void* end = std::memchr(text, 0, size);
  const size_t n = end ? static_cast<size_t>(static_cast<const unsigned char*>(end) - text) : size;
  return std::string(reinterpret_cast<const char*>(text), n);
}

PixFormat fromV4l2(const v4l2_pix_format& pix) {
  return PixFormat{pix.width,        pix.height,    pix.pixelformat,
                   pix.bytesperline, pix.sizeimage, std::nullopt};
}

}  // namespace

LinuxV4l2Device::LinuxV4l2Device(std::string path) : path_(std::move(path)) {}

int LinuxV4l2Device::xioctl(unsigned long request, void* arg) const {
  int r = 0;
  do {
    r = ::ioctl(fd_.get(), request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

Error LinuxV4l2Device::failure(const char* what, int err) const {
  return Error::device(path_ + ": " + what + ": " + std::strerror(err));
}

Status LinuxV4l2Device::open() {
  if (fd_.isValid()) {
    return Ok{};
  }
  int fd = -1;
  do {
    fd = ::open(path_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    return failure("open", errno);
  }
  fd_.reset(fd);
  return Ok{};
}

void LinuxV4l2Device::close() {
  fd_.reset();
}

Result<DeviceCaps> LinuxV4l2Device::queryCapabilities() {
  v4l2_capability cap{};
  if (xioctl(VIDIOC_QUERYCAP, &cap) < 0) {
    return failure("VIDIOC_QUERYCAP", errno);
  }
  // device_caps describe this node; capabilities the whole device.
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  DeviceCaps out;
  out.driver = fromBytes(cap.driver, sizeof cap.driver);
  out.card = fromBytes(cap.card, sizeof cap.card);
  out.bus_info = fromBytes(cap.bus_info, sizeof cap.bus_info);
  out.video_capture = (caps & V4L2_CAP_VIDEO_CAPTURE) != 0;
  out.streaming = (caps & V4L2_CAP_STREAMING) != 0;
  return out;
}

Result<std::vector<FormatDesc>> LinuxV4l2Device::formats() {
  std::vector<FormatDesc> out;
  for (uint32_t i = 0;; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(VIDIOC_ENUM_FMT, &desc) < 0) {
      if (errno == EINVAL) {
        break;  // the end of the list
      }
      return failure("VIDIOC_ENUM_FMT", errno);
    }
    out.push_back(
        FormatDesc{desc.pixelformat, fromBytes(desc.description, sizeof desc.description)});
  }
  return out;
}

Result<std::vector<FrameSizeRange>> LinuxV4l2Device::frameSizes(uint32_t pixelformat) {
  std::vector<FrameSizeRange> out;
  for (uint32_t i = 0;; ++i) {
    v4l2_frmsizeenum size{};
    size.index = i;
    size.pixel_format = pixelformat;
    if (xioctl(VIDIOC_ENUM_FRAMESIZES, &size) < 0) {
      if (errno == EINVAL || (errno == ENOTTY && i == 0)) {
        break;  // the end of the list, or a driver that does not enumerate sizes
      }
      return failure("VIDIOC_ENUM_FRAMESIZES", errno);
    }
    if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      const auto& d = size.discrete;
      out.push_back(FrameSizeRange{d.width, d.width, 1, d.height, d.height, 1});
    } else {
      const auto& s = size.stepwise;
      out.push_back(FrameSizeRange{s.min_width, s.max_width, std::max(1u, s.step_width),
                                   s.min_height, s.max_height, std::max(1u, s.step_height)});
      break;  // stepwise and continuous have a single entry
    }
  }
  return out;
}

Result<PixFormat> LinuxV4l2Device::format() {
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_G_FMT, &fmt) < 0) {
    return failure("VIDIOC_G_FMT", errno);
  }
  return fromV4l2(fmt.fmt.pix);
}

Result<PixFormat> LinuxV4l2Device::setFormat(const PixFormat& wanted) {
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = wanted.width;
  fmt.fmt.pix.height = wanted.height;
  fmt.fmt.pix.pixelformat = wanted.pixelformat;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = wanted.bytesperline;
  if (xioctl(VIDIOC_S_FMT, &fmt) < 0) {
    return failure("VIDIOC_S_FMT", errno);
  }
  return fromV4l2(fmt.fmt.pix);
}

Result<std::optional<double>> LinuxV4l2Device::setFrameRate(double fps) {
  const auto unsupported = [](int err) { return err == ENOTTY || err == EINVAL; };
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_G_PARM, &parm) < 0) {
    if (unsupported(errno)) {
      return std::optional<double>{};
    }
    return failure("VIDIOC_G_PARM", errno);
  }
  if ((parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) == 0) {
    return std::optional<double>{};  // the driver's own pace (vivid's loopback, some webcams)
  }
  // The frame interval as a fraction: 1000 / (1000 * fps) seconds.
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator = static_cast<uint32_t>(std::lround(fps * 1000.0));
  if (xioctl(VIDIOC_S_PARM, &parm) < 0) {
    if (unsupported(errno)) {
      return std::optional<double>{};
    }
    return failure("VIDIOC_S_PARM", errno);
  }
  // What the driver granted, which may be another rate.
  const v4l2_fract granted = parm.parm.capture.timeperframe;
  if (granted.numerator == 0 || granted.denominator == 0) {
    return std::optional<double>{};
  }
  return std::optional<double>{static_cast<double>(granted.denominator) / granted.numerator};
}

Result<uint32_t> LinuxV4l2Device::requestBuffers(uint32_t count) {
  v4l2_requestbuffers req{};
  req.count = count;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_REQBUFS, &req) < 0) {
    return failure("VIDIOC_REQBUFS", errno);
  }
  return req.count;
}

Result<BufferPlacement> LinuxV4l2Device::queryBuffer(uint32_t index) {
  v4l2_buffer buf{};
  buf.index = index;
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_QUERYBUF, &buf) < 0) {
    return failure("VIDIOC_QUERYBUF", errno);
  }
  return BufferPlacement{buf.length, buf.m.offset};
}

Result<const uint8_t*> LinuxV4l2Device::map(const BufferPlacement& placement) {
  void* p = ::mmap(nullptr, placement.length, PROT_READ, MAP_SHARED, fd_.get(),
                   static_cast<off_t>(placement.offset));
  if (p == MAP_FAILED) {
    return failure("mmap", errno);
  }
  return static_cast<const uint8_t*>(p);
}

void LinuxV4l2Device::unmap(const uint8_t* data, uint32_t length) {
  if (data != nullptr) {
    ::munmap(const_cast<uint8_t*>(data), length);
  }
}

Status LinuxV4l2Device::queueBuffer(uint32_t index) {
  v4l2_buffer buf{};
  buf.index = index;
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_QBUF, &buf) < 0) {
    return failure("VIDIOC_QBUF", errno);
  }
  return Ok{};
}

Result<std::optional<DequeuedBuffer>> LinuxV4l2Device::dequeueBuffer() {
  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_DQBUF, &buf) < 0) {
    if (errno == EAGAIN) {
      return std::optional<DequeuedBuffer>{};
    }
    return failure("VIDIOC_DQBUF", errno);
  }
  DequeuedBuffer out;
  out.index = buf.index;
  out.bytesused = buf.bytesused;
  out.sequence = buf.sequence;
  out.timestamp_ns = static_cast<int64_t>(buf.timestamp.tv_sec) * 1'000'000'000 +
                     static_cast<int64_t>(buf.timestamp.tv_usec) * 1'000;
  switch (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) {
    case V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC:
      out.clock = TimestampClock::Monotonic;
      break;
    case V4L2_BUF_FLAG_TIMESTAMP_COPY:
      out.clock = TimestampClock::Copy;
      break;
    default:
      out.clock = TimestampClock::Unknown;
      break;
  }
  out.error = (buf.flags & V4L2_BUF_FLAG_ERROR) != 0;
  return std::optional<DequeuedBuffer>{out};
}

Status LinuxV4l2Device::streamOn() {
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_STREAMON, &type) < 0) {
    return failure("VIDIOC_STREAMON", errno);
  }
  return Ok{};
}

Status LinuxV4l2Device::streamOff() {
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_STREAMOFF, &type) < 0) {
    return failure("VIDIOC_STREAMOFF", errno);
  }
  return Ok{};
}

}  // namespace lenslet::hal::v4l2

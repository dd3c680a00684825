#include "tests/support/fake_v4l2_device.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace lenslet::test {

using hal::v4l2::BufferPlacement;
using hal::v4l2::DequeuedBuffer;
using hal::v4l2::DeviceCaps;
using hal::v4l2::FormatDesc;
using hal::v4l2::FrameSizeRange;
using hal::v4l2::PixFormat;

namespace {
constexpr uint32_t kOffsetStep = 1u << 20;  // buffer i maps at offset i << 20
}

FakeV4l2Device::FakeV4l2Device(std::string path, std::vector<FakeFormat> formats, std::string card)
    : path_(std::move(path)), formats_(std::move(formats)) {
  Result<hal::UniqueFd> fd = hal::makeEventFd();
  if (!fd) {
    throw std::runtime_error(fd.error().message);
  }
  event_ = std::move(fd).value();
  caps_ = DeviceCaps{"fake", std::move(card), "platform:fake", true, true};
}

Error FakeV4l2Device::failure(const char* ioctl, int err) const {
  return Error::device(path_ + ": " + ioctl + ": " + std::strerror(err));
}

void FakeV4l2Device::updateReadableLocked() {
  (void)hal::drainEventFd(event_.get());
  if (gone_ || !filled_.empty()) {
    hal::signalEventFd(event_.get());
  }
}

bool FakeV4l2Device::pushFrame(const std::vector<uint8_t>& bytes, int64_t timestamp_ns, bool error,
                               hal::v4l2::TimestampClock clock) {
  const std::lock_guard lock(mutex_);
  return pushFrameLocked(bytes, timestamp_ns, error, clock);
}

void FakeV4l2Device::refillOnQueue(std::vector<uint8_t> bytes, int64_t first_ns, int64_t step_ns) {
  const std::lock_guard lock(mutex_);
  refill_ = Refill{std::move(bytes), first_ns, step_ns};
  refillLocked();
}

void FakeV4l2Device::refillLocked() {
  if (!refill_) {
    return;
  }
  while (streaming_ && !gone_ && !queued_.empty()) {
    pushFrameLocked(refill_->bytes, refill_->next_ns, false, hal::v4l2::TimestampClock::Monotonic);
    refill_->next_ns += refill_->step_ns;
  }
}

bool FakeV4l2Device::pushFrameLocked(const std::vector<uint8_t>& bytes, int64_t timestamp_ns,
                                     bool error, hal::v4l2::TimestampClock clock) {
  const uint32_t sequence = sequence_++;
  if (!streaming_ || gone_ || queued_.empty()) {
    return false;
  }
  const uint32_t index = queued_.front();
  queued_.pop_front();
  Buffer& b = buffers_[index];
  const size_t n = std::min(bytes.size(), b.storage.size());
  std::copy_n(bytes.begin(), n, b.storage.begin());
  b.owner = Owner::Filled;
  filled_.push_back(
      DequeuedBuffer{index, static_cast<uint32_t>(n), sequence, timestamp_ns, clock, error});
  updateReadableLocked();
  return true;
}

void FakeV4l2Device::vanish() {
  const std::lock_guard lock(mutex_);
  gone_ = true;
  updateReadableLocked();
}

void FakeV4l2Device::reappear() {
  const std::lock_guard lock(mutex_);
  gone_ = false;
  updateReadableLocked();
}

void FakeV4l2Device::forceDriverFormat(uint32_t pixelformat) {
  const std::lock_guard lock(mutex_);
  forced_format_ = pixelformat;
}

void FakeV4l2Device::setCaps(DeviceCaps caps) {
  const std::lock_guard lock(mutex_);
  caps_ = std::move(caps);
}

bool FakeV4l2Device::streaming() const {
  const std::lock_guard lock(mutex_);
  return streaming_;
}

int FakeV4l2Device::opens() const {
  const std::lock_guard lock(mutex_);
  return opens_;
}

size_t FakeV4l2Device::queuedNow() const {
  const std::lock_guard lock(mutex_);
  return queued_.size();
}

size_t FakeV4l2Device::filledNow() const {
  const std::lock_guard lock(mutex_);
  return filled_.size();
}

uint64_t FakeV4l2Device::dequeuedTotal() const {
  const std::lock_guard lock(mutex_);
  return dequeued_total_;
}

uint64_t FakeV4l2Device::requeuedTotal() const {
  const std::lock_guard lock(mutex_);
  return requeued_total_;
}

uint32_t FakeV4l2Device::bufferCount() const {
  const std::lock_guard lock(mutex_);
  return static_cast<uint32_t>(buffers_.size());
}

std::optional<PixFormat> FakeV4l2Device::currentFormat() const {
  const std::lock_guard lock(mutex_);
  return format_;
}

double FakeV4l2Device::frameRate() const {
  const std::lock_guard lock(mutex_);
  return fps_;
}

Status FakeV4l2Device::open() {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("open", ENOENT);
  }
  if (!open_) {
    open_ = true;
    ++opens_;
  }
  return Ok{};
}

void FakeV4l2Device::close() {
  const std::lock_guard lock(mutex_);
  open_ = false;
  streaming_ = false;
  buffers_.clear();
  queued_.clear();
  filled_.clear();
  updateReadableLocked();
}

bool FakeV4l2Device::isOpen() const {
  const std::lock_guard lock(mutex_);
  return open_;
}

int FakeV4l2Device::pollFd() const {
  const std::lock_guard lock(mutex_);
  return open_ ? event_.get() : -1;
}

Result<DeviceCaps> FakeV4l2Device::queryCapabilities() {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_QUERYCAP", ENODEV);
  }
  return caps_;
}

Result<std::vector<FormatDesc>> FakeV4l2Device::formats() {
  std::vector<FormatDesc> out;
  for (const FakeFormat& f : formats_) {
    out.push_back(f.desc);
  }
  return out;
}

Result<std::vector<FrameSizeRange>> FakeV4l2Device::frameSizes(uint32_t pixelformat) {
  for (const FakeFormat& f : formats_) {
    if (f.desc.pixelformat == pixelformat) {
      return f.sizes;
    }
  }
  return failure("VIDIOC_ENUM_FRAMESIZES", EINVAL);
}

Result<PixFormat> FakeV4l2Device::format() {
  const std::lock_guard lock(mutex_);
  if (!format_) {
    return failure("VIDIOC_G_FMT", EINVAL);
  }
  return *format_;
}

Result<PixFormat> FakeV4l2Device::setFormat(const PixFormat& wanted) {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_S_FMT", ENODEV);
  }
  if (streaming_ || !buffers_.empty()) {
    return failure("VIDIOC_S_FMT", EBUSY);
  }
  PixFormat set = wanted;
  if (forced_format_) {
    set.pixelformat = *forced_format_;
  }
  // Real drivers pad rows; so does the fake (to 8 bytes beyond packed).
  const uint32_t bpp = set.pixelformat == hal::v4l2::fourcc('R', 'G', 'B', '3') ? 3 : 2;
  set.bytesperline = set.width * bpp + 8;
  set.sizeimage = set.bytesperline * set.height;
  if (set.pixelformat == hal::v4l2::fourcc('M', 'J', 'P', 'G')) {
    set.bytesperline = 0;
    set.sizeimage = set.width * set.height * 3;  // room for a JPEG
  }
  format_ = set;
  return set;
}

Result<std::optional<double>> FakeV4l2Device::setFrameRate(double fps) {
  const std::lock_guard lock(mutex_);
  if (refuse_rate_) {
    return std::optional<double>{};
  }
  fps_ = granted_fps_.value_or(fps);
  return std::optional<double>{fps_};
}

void FakeV4l2Device::refuseFrameRate() {
  const std::lock_guard lock(mutex_);
  refuse_rate_ = true;
}

void FakeV4l2Device::grantFrameRate(double granted_fps) {
  const std::lock_guard lock(mutex_);
  granted_fps_ = granted_fps;
}

Result<uint32_t> FakeV4l2Device::requestBuffers(uint32_t count) {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_REQBUFS", ENODEV);
  }
  if (streaming_) {
    return failure("VIDIOC_REQBUFS", EBUSY);
  }
  buffers_.clear();
  queued_.clear();
  filled_.clear();
  const size_t size = format_ ? format_->sizeimage : 0;
  for (uint32_t i = 0; i < count; ++i) {
    buffers_.push_back(Buffer{std::vector<uint8_t>(size), Owner::App, false});
  }
  return count;
}

Result<BufferPlacement> FakeV4l2Device::queryBuffer(uint32_t index) {
  const std::lock_guard lock(mutex_);
  if (index >= buffers_.size()) {
    return failure("VIDIOC_QUERYBUF", EINVAL);
  }
  return BufferPlacement{static_cast<uint32_t>(buffers_[index].storage.size()),
                         index * kOffsetStep};
}

Result<const uint8_t*> FakeV4l2Device::map(const BufferPlacement& placement) {
  const std::lock_guard lock(mutex_);
  const uint32_t index = placement.offset / kOffsetStep;
  if (index >= buffers_.size() || placement.length != buffers_[index].storage.size()) {
    return failure("mmap", EINVAL);
  }
  return static_cast<const uint8_t*>(buffers_[index].storage.data());
}

void FakeV4l2Device::unmap(const uint8_t* /*data*/, uint32_t /*length*/) {}

Status FakeV4l2Device::queueBuffer(uint32_t index) {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_QBUF", ENODEV);
  }
  if (index >= buffers_.size() || buffers_[index].owner != Owner::App) {
    return failure("VIDIOC_QBUF", EINVAL);
  }
  Buffer& b = buffers_[index];
  b.owner = Owner::Queued;
  if (b.was_dequeued) {
    ++requeued_total_;
    b.was_dequeued = false;
  }
  queued_.push_back(index);
  refillLocked();
  return Ok{};
}

Result<std::optional<DequeuedBuffer>> FakeV4l2Device::dequeueBuffer() {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_DQBUF", ENODEV);
  }
  if (!streaming_ || filled_.empty()) {
    return std::optional<DequeuedBuffer>{};
  }
  DequeuedBuffer out = filled_.front();
  filled_.pop_front();
  buffers_[out.index].owner = Owner::App;
  buffers_[out.index].was_dequeued = true;
  ++dequeued_total_;
  updateReadableLocked();
  return std::optional<DequeuedBuffer>{out};
}

Status FakeV4l2Device::streamOn() {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_STREAMON", ENODEV);
  }
  streaming_ = true;
  sequence_ = 0;
  refillLocked();
  return Ok{};
}

Status FakeV4l2Device::streamOff() {
  const std::lock_guard lock(mutex_);
  if (gone_) {
    return failure("VIDIOC_STREAMOFF", ENODEV);
  }
  streaming_ = false;
  // Like a driver: every buffer comes back to the application.
  for (Buffer& b : buffers_) {
    b.owner = Owner::App;
  }
  queued_.clear();
  filled_.clear();
  updateReadableLocked();
  return Ok{};
}

}  // namespace lenslet::test

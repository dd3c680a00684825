#pragma once
// The real V4L2 node: <linux/videodev2.h> ioctls on a non-blocking fd, mmap
// buffers, EINTR retried.

#include <string>

#include "hal/unique_fd.h"
#include "hal/v4l2/v4l2_device.h"

namespace lenslet::hal::v4l2 {

class LinuxV4l2Device final : public V4l2Device {
 public:
  explicit LinuxV4l2Device(std::string path);

  const std::string& path() const override { return path_; }
  Status open() override;
  void close() override;
  bool isOpen() const override { return fd_.isValid(); }
  int pollFd() const override { return fd_.get(); }

  Result<DeviceCaps> queryCapabilities() override;
  Result<std::vector<FormatDesc>> formats() override;
  Result<std::vector<FrameSizeRange>> frameSizes(uint32_t pixelformat) override;
  Result<PixFormat> format() override;
  Result<PixFormat> setFormat(const PixFormat& wanted) override;
  Result<std::optional<double>> setFrameRate(double fps) override;

  Result<uint32_t> requestBuffers(uint32_t count) override;
  Result<BufferPlacement> queryBuffer(uint32_t index) override;
  Result<const uint8_t*> map(const BufferPlacement& placement) override;
  void unmap(const uint8_t* data, uint32_t length) override;

  Status queueBuffer(uint32_t index) override;
  Result<std::optional<DequeuedBuffer>> dequeueBuffer() override;
  Status streamOn() override;
  Status streamOff() override;

 private:
  // ioctl with EINTR retried; -1 with errno set on failure.
  int xioctl(unsigned long request, void* arg) const;
  Error failure(const char* what, int err) const;

  std::string path_;
  UniqueFd fd_;
};

}  // namespace lenslet::hal::v4l2

#pragma once
// DrmDevice over libdrm on a real card node (/dev/dri/cardN), opened
// O_RDWR | O_CLOEXEC. Opening makes us DRM master implicitly when nobody
// else is; isMaster() says whether that happened.

#include <memory>
#include <string>
#include <vector>

#include "hal/kms/drm_device.h"
#include "hal/unique_fd.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::kms {

class LibdrmDevice final : public DrmDevice {
 public:
  static Result<std::unique_ptr<DrmDevice>> open(const std::string& path);
  // /dev/dri/card* in numeric order.
  static std::vector<std::string> listCards();
  // list + open over the real devices.
  static DrmCards cards();

  const std::string& path() const override { return path_; }
  int fd() const override { return fd_.get(); }

  bool isMaster() const override;
  Status setMaster() override;
  Status dropMaster() override;
  Status setClientCap(DrmClientCap cap, bool enable) override;

  Result<DrmResourceIds> resources() override;
  Result<DrmConnectorInfo> connector(uint32_t id, bool probe) override;
  Result<DrmEncoderInfo> encoder(uint32_t id) override;
  Result<DrmCrtcInfo> crtc(uint32_t id) override;
  Result<std::vector<uint32_t>> planes() override;
  Result<DrmPlaneInfo> plane(uint32_t id) override;
  Result<std::vector<DrmProperty>> properties(uint32_t object_id, DrmObjectType type) override;

  Result<DumbBuffer> createDumbBuffer(uint32_t width, uint32_t height, uint32_t bpp) override;
  Result<uint8_t*> mapDumbBuffer(const DumbBuffer& buffer) override;
  void unmapDumbBuffer(uint8_t* data, uint64_t size) override;
  Status destroyDumbBuffer(uint32_t handle) override;
  Result<uint32_t> addFramebuffer(const DumbBuffer& buffer, uint32_t fourcc) override;
  Status removeFramebuffer(uint32_t fb_id) override;

  Result<uint32_t> createModeBlob(const DrmModeInfo& mode) override;
  Status destroyBlob(uint32_t blob_id) override;
  Status atomicCommit(const std::vector<AtomicProperty>& request, AtomicFlags flags,
                      uint64_t user_data) override;

  Status setCrtc(uint32_t crtc_id, uint32_t fb_id, uint32_t x, uint32_t y,
                 const std::vector<uint32_t>& connector_ids,
                 const std::optional<DrmModeInfo>& mode) override;
  Status pageFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data) override;

  Result<std::vector<PageFlipEvent>> readEvents() override;

 private:
  LibdrmDevice(std::string path, UniqueFd fd) : path_(std::move(path)), fd_(std::move(fd)) {}
  // "<path>: <call>: <errno text>" for the errno left by the failed call.
  Error failure(const char* call, int err) const;

  std::string path_;
  UniqueFd fd_;
};

}  // namespace lenslet::hal::kms

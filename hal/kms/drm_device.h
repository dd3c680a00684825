#pragma once
// The boundary between the KMS display and libdrm: exactly the calls the
// backend makes, in our own plain types, each failure an Error whose message
// names the card, the call and the errno text. LibdrmDevice implements it
// over a real /dev/dri/cardN; tests/support/fake_drm_device.h fakes it, so
// KmsDisplay's logic runs in CI, which has no DRM device.
//
// One DrmDevice is one open card node. Not thread-safe: the event loop owns it.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/result.h"

namespace lenslet::hal::kms {

// A display timing, as drmModeModeInfo holds it (all fields, so that a mode
// read from a connector can be handed back for a modeset unchanged).
struct DrmModeInfo {
  uint32_t clock_khz = 0;
  uint16_t hdisplay = 0, hsync_start = 0, hsync_end = 0, htotal = 0, hskew = 0;
  uint16_t vdisplay = 0, vsync_start = 0, vsync_end = 0, vtotal = 0, vscan = 0;
  uint32_t vrefresh = 0;  // Hz, rounded by the kernel
  uint32_t flags = 0;     // DRM_MODE_FLAG_*
  uint32_t type = 0;      // DRM_MODE_TYPE_*
  std::string name;       // the kernel's name, e.g. "3840x2160"

  bool preferred() const { return (type & kTypePreferred) != 0; }
  bool interlaced() const { return (flags & kFlagInterlace) != 0; }
  // From the pixel clock and totals (e.g. 59.94), else vrefresh.
  double refreshHz() const;

  static constexpr uint32_t kTypePreferred = 1u << 3;  // DRM_MODE_TYPE_PREFERRED
  static constexpr uint32_t kFlagInterlace = 1u << 4;  // DRM_MODE_FLAG_INTERLACE
};

enum class ConnectorStatus { Connected, Disconnected, Unknown };

struct DrmConnectorInfo {
  uint32_t id = 0;
  std::string name;  // libdrm's type name + "-" + type id, e.g. "HDMI-A-1"
  ConnectorStatus status = ConnectorStatus::Unknown;
  std::vector<DrmModeInfo> modes;
  uint32_t encoder_id = 0;  // the current encoder, 0 if none
  std::vector<uint32_t> encoder_ids;
};

struct DrmEncoderInfo {
  uint32_t id = 0;
  uint32_t crtc_id = 0;         // current, 0 if none
  uint32_t possible_crtcs = 0;  // bit i: the i-th CRTC of DrmResourceIds::crtcs
};

struct DrmCrtcInfo {
  uint32_t id = 0;
  uint32_t fb_id = 0;
  uint32_t x = 0, y = 0;
  std::optional<DrmModeInfo> mode;  // nullopt: the CRTC is off
};

struct DrmPlaneInfo {
  uint32_t id = 0;
  uint32_t crtc_id = 0;
  uint32_t fb_id = 0;
  uint32_t possible_crtcs = 0;
  std::vector<uint32_t> formats;  // fourcc codes
};

struct DrmResourceIds {
  std::vector<uint32_t> crtcs;
  std::vector<uint32_t> encoders;
  std::vector<uint32_t> connectors;
};

enum class DrmObjectType { Connector, Crtc, Plane };

struct DrmProperty {
  uint32_t id = 0;
  std::string name;  // e.g. "FB_ID", "type"
  uint64_t value = 0;
};

enum class DrmClientCap { UniversalPlanes, Atomic };

struct DumbBuffer {
  uint32_t handle = 0;
  uint32_t width = 0, height = 0;
  uint32_t pitch = 0;  // bytes per row, at least width * bpp / 8
  uint64_t size = 0;   // bytes
};

// One property of one object in an atomic request.
struct AtomicProperty {
  uint32_t object_id = 0;
  uint32_t property_id = 0;
  uint64_t value = 0;
};

struct AtomicFlags {
  bool test_only = false;        // DRM_MODE_ATOMIC_TEST_ONLY: check, change nothing
  bool nonblock = false;         // DRM_MODE_ATOMIC_NONBLOCK
  bool allow_modeset = false;    // DRM_MODE_ATOMIC_ALLOW_MODESET
  bool page_flip_event = false;  // DRM_MODE_PAGE_FLIP_EVENT: an event carries user_data back
};

// A completed flip, read from the device fd.
struct PageFlipEvent {
  uint64_t user_data = 0;    // as given to the commit (our frame sequence)
  int64_t timestamp_ns = 0;  // the vblank, CLOCK_MONOTONIC
  uint32_t crtc_id = 0;
};

constexpr uint32_t kFourccXrgb8888 = 0x34325258;  // 'X' 'R' '2' '4', DRM_FORMAT_XRGB8888
constexpr uint64_t kPlaneTypePrimary = 1;         // DRM_PLANE_TYPE_PRIMARY

class DrmDevice {
 public:
  virtual ~DrmDevice() = default;

  virtual const std::string& path() const = 0;
  // Readable when page-flip events are waiting.
  virtual int fd() const = 0;

  virtual bool isMaster() const = 0;
  virtual Status setMaster() = 0;
  virtual Status dropMaster() = 0;
  virtual Status setClientCap(DrmClientCap cap, bool enable) = 0;

  virtual Result<DrmResourceIds> resources() = 0;
  // probe: ask the driver to re-detect (reads EDID, slow); else the cached state.
  virtual Result<DrmConnectorInfo> connector(uint32_t id, bool probe) = 0;
  virtual Result<DrmEncoderInfo> encoder(uint32_t id) = 0;
  virtual Result<DrmCrtcInfo> crtc(uint32_t id) = 0;
  virtual Result<std::vector<uint32_t>> planes() = 0;
  virtual Result<DrmPlaneInfo> plane(uint32_t id) = 0;
  virtual Result<std::vector<DrmProperty>> properties(uint32_t object_id, DrmObjectType type) = 0;

  virtual Result<DumbBuffer> createDumbBuffer(uint32_t width, uint32_t height, uint32_t bpp) = 0;
  // Maps the whole buffer for writing (size bytes).
  virtual Result<uint8_t*> mapDumbBuffer(const DumbBuffer& buffer) = 0;
  virtual void unmapDumbBuffer(uint8_t* data, uint64_t size) = 0;
  virtual Status destroyDumbBuffer(uint32_t handle) = 0;
  // drmModeAddFB2 with one plane at offset 0.
  virtual Result<uint32_t> addFramebuffer(const DumbBuffer& buffer, uint32_t fourcc) = 0;
  virtual Status removeFramebuffer(uint32_t fb_id) = 0;

  virtual Result<uint32_t> createModeBlob(const DrmModeInfo& mode) = 0;
  virtual Status destroyBlob(uint32_t blob_id) = 0;
  virtual Status atomicCommit(const std::vector<AtomicProperty>& request, AtomicFlags flags,
                              uint64_t user_data) = 0;

  // Legacy modesetting. mode nullopt with fb 0 and no connectors turns the CRTC off.
  virtual Status setCrtc(uint32_t crtc_id, uint32_t fb_id, uint32_t x, uint32_t y,
                         const std::vector<uint32_t>& connector_ids,
                         const std::optional<DrmModeInfo>& mode) = 0;
  // Always with DRM_MODE_PAGE_FLIP_EVENT.
  virtual Status pageFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data) = 0;

  // The page-flip events waiting, without blocking (none if fd() is not readable).
  virtual Result<std::vector<PageFlipEvent>> readEvents() = 0;
};

// How the display finds and opens cards (real: /dev/dri/card*; tests: fakes).
struct DrmCards {
  std::function<std::vector<std::string>()> list;  // card node paths, in order
  std::function<Result<std::unique_ptr<DrmDevice>>(const std::string& path)> open;
};

}  // namespace lenslet::hal::kms

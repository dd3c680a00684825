#pragma once
// The KMS display: a Display backend that scans panel frames out through
// DRM/KMS (libdrm), over the DrmDevice boundary (drm_device.h).
//
// Start-up (the factory): chooses the card (the configured one, or the first
// /dev/dri/card* with a connected connector), the connector (by name, or the
// first connected one with modes), logs every connector and its modes, takes
// DRM master, and sets the mode (the configured one, or the connector's
// preferred one). The display comes back with currentMode() set and black on
// screen; the service need not call setMode().
//
// Commit paths: atomic (client caps UNIVERSAL_PLANES + ATOMIC) with a
// TEST_ONLY | ALLOW_MODESET commit before each modeset; when the caps are
// refused, the device lacks the properties, the test commit fails, or
// force_legacy is set, legacy drmModeSetCrtc + drmModePageFlip. The log says
// which. A modeset is blocking and asks for no flip event; after it, each
// frame is one non-blocking flip with a page-flip event whose user data is
// the frame's sequence number (an integer, never a pointer, so that an event
// arriving after an unplug or a new modeset is recognised as stale).
//
// Buffers: three dumb XRGB8888 buffers of the mode's size. A frame is
// converted into a cached XRGB copy in ordinary memory and copied row by row
// into the mapped buffer (which has its own pitch); mapped memory is never
// read (often write-combined: reads are very slow).
//
// Hotplug: checkLink() re-reads the connector. Disconnected: presents fail,
// and the CRTC is switched off once no flip is in flight (so the next
// modeset starts clean). When it is connected again: re-probes the modes,
// sets the mode again (the same one if still offered, else the configured
// or preferred one) and returns Restored once.
//
// DRM master held by another process: an Error reading "<card>: another
// process holds DRM master (a desktop or another lensletd?); will retry",
// from the factory or setMode(); the service retries later.
//
// Destruction: waits briefly for a flip in flight, restores the CRTC saved at
// start (the console comes back), frees the buffers, drops master.
//
// Logs through the category "kms" (hal/log.h): connectors, modes and
// planes at info, refusals it works around at warning.
//
// Settings ([display.kms]):
//   card = "/dev/dri/card0"   # default: the first card with a connected connector
//   connector = "HDMI-A-1"    # default: the first connected connector
//   mode = "3840x2160@60"     # or "3840x2160" (its preferred rate); default: preferred
//   force_legacy = false      # true: never atomic
//   flip_timeout_ms = 1000    # a flip with no event after this long is given up, 10 .. 60000

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "hal/backend_registry.h"
#include "hal/display.h"
#include "hal/kms/drm_device.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::kms {

struct KmsOptions {
  std::string card;       // empty: auto
  std::string connector;  // empty: first connected
  std::string mode;       // empty: preferred; "WxH" or "WxH@R"
  bool force_legacy = false;
  // A flip whose event has not come after this long is given up (its event,
  // if it comes later, is dropped as stale). ms.
  int flip_timeout_ms = 1000;
  // CLOCK_MONOTONIC in ns, for the flip timeout; default: the steady clock.
  std::function<int64_t()> now_ns;
};

// A parsed "WxH" / "WxH@R" (refresh_hz 0 when not given); nullopt if malformed.
struct ModeRequest {
  int width = 0;
  int height = 0;
  double refresh_hz = 0;
};
std::optional<ModeRequest> parseModeRequest(const std::string& text);

class KmsDisplay final : public Display {
 public:
  // Opens, chooses and sets the mode (see above).
  // Runs on: the event loop thread (start-up).
  static Result<std::unique_ptr<KmsDisplay>> open(KmsOptions options, const DrmCards& cards);

  // The "kms" display backend's factory (settings above), over `cards`.
  static Result<std::unique_ptr<Display>> create(const BackendContext& ctx, const DrmCards& cards);

  ~KmsDisplay() override;

  std::vector<DisplayMode> modes() const override;
  int eventFd() const override { return device_->fd(); }
  DisplayLink checkLink() override;

  const std::string& cardPath() const { return device_->path(); }
  const std::string& connectorName() const { return connector_.name; }
  bool atomic() const { return atomic_; }

 protected:
  Status setModeDevice(const DisplayMode& mode) override;
  Status commitDevice(const cv::Mat& panel_bgr, uint64_t sequence) override;
  std::optional<int64_t> takeCompletedFlipDevice() override;
  int discardEventsDevice() override;
  bool flipTimedOutDevice() override;

 private:
  struct Buffer {
    DumbBuffer dumb;
    uint8_t* map = nullptr;
    uint32_t fb_id = 0;
  };
  // Atomic property ids, found at start-up.
  struct AtomicIds {
    uint32_t connector_crtc_id = 0;
    uint32_t crtc_mode_id = 0, crtc_active = 0;
    uint32_t plane_fb_id = 0, plane_crtc_id = 0;
    uint32_t plane_src_x = 0, plane_src_y = 0, plane_src_w = 0, plane_src_h = 0;
    uint32_t plane_crtc_x = 0, plane_crtc_y = 0, plane_crtc_w = 0, plane_crtc_h = 0;
  };
  struct InFlight {
    uint64_t sequence = 0;
    size_t buffer = 0;
    int64_t committed_ns = 0;
  };
  // A plane a previous DRM master left on our CRTC (a cursor, an overlay).
  struct LeftoverPlane {
    uint32_t id = 0;
    uint32_t fb_id_prop = 0, crtc_id_prop = 0;
  };

  KmsDisplay(KmsOptions options, std::unique_ptr<DrmDevice> device, DrmConnectorInfo connector);

  std::string where() const;  // "<card> <connector>"
  Status setUp();
  Status ensureMaster();
  Status chooseCrtc();
  // Finds the primary plane and the property ids; an Error says why atomic cannot be used.
  Status prepareAtomic();
  Status makeBuffers(uint32_t width, uint32_t height);
  void freeBuffers();
  std::vector<AtomicProperty> modesetRequest(uint32_t blob_id, uint32_t fb_id, uint32_t width,
                                             uint32_t height) const;
  void switchCrtcOff();
  void waitForFlip(int timeout_ms);
  // Forgets the flip in flight; its buffer may be on screen or not.
  void giveUpFlip();
  // A late event of the flip given up: that buffer is on screen now.
  void noteEvent(const PageFlipEvent& event);
  int64_t nowNs() const;
  const DrmModeInfo* findMode(const DisplayMode& mode) const;
  std::optional<DisplayMode> modeToRestore() const;

  KmsOptions options_;
  std::unique_ptr<DrmDevice> device_;
  DrmConnectorInfo connector_;
  uint32_t crtc_id_ = 0;
  size_t crtc_index_ = 0;  // in resources().crtcs, for possible_crtcs bits
  uint32_t plane_id_ = 0;
  bool atomic_ = false;
  AtomicIds ids_;
  std::optional<DrmCrtcInfo> saved_crtc_;
  std::vector<uint32_t> saved_connectors_;      // what the saved CRTC drove
  std::vector<LeftoverPlane> leftover_planes_;  // switched off by the atomic modeset
  bool modeset_tried_ = false;                  // the CRTC may no longer show the console
  uint32_t mode_blob_ = 0;

  std::vector<Buffer> buffers_;
  size_t front_ = 0;  // the buffer on screen
  std::optional<InFlight> in_flight_;
  std::optional<InFlight> given_up_;  // a flip forgotten before its event came
  cv::Mat staging_;                   // XRGB8888 in ordinary (cached) memory

  bool link_lost_ = false;
  bool crtc_off_ = false;
};

}  // namespace lenslet::hal::kms

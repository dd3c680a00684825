#pragma once
// A fake DrmDevice for the KMS display's tests: one CRTC (or more), one
// encoder per connector, an overlay plane and a primary plane (and, on
// request, a second primary plane), and connectors the test scripts (names,
// status, modes, which is preferred). The console shows on the first CRTC,
// driving the first connected connector that has modes. It can refuse atomic, refuse the
// TEST_ONLY commit, or belong to a card whose DRM master another process
// holds; the test unplugs and replugs connectors and completes page flips
// itself (the fd is an eventfd that becomes readable; the event carries the
// user data the commit gave).
//
// Everything the display does is recorded in a FakeDrmRecord that outlives
// the device (so a test can look at what the destructor did). Each flip's
// framebuffer is copied at commit time. Dumb buffers start filled with
// kPoison and are poisoned again after each flip is copied, so a frame that
// was not written in full (or was built from what the map held) shows it.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hal/kms/drm_device.h"
#include "hal/unique_fd.h"

namespace lenslet::testing {

namespace fake_drm {
constexpr uint32_t kCrtc = 31;     // the first CRTC; more are kCrtc + 1, ...
constexpr uint32_t kEncoder = 21;  // the first connector's; the i-th's is kEncoder + i
constexpr uint32_t kOverlayPlane = 40;
constexpr uint32_t kPrimaryPlane = 41;
constexpr uint32_t kConsolePlane = 42;  // FakeCardSpec::console_on_second_primary
constexpr uint32_t kConsoleFb = 7;      // what the CRTC shows before the display starts
constexpr uint32_t kLeftoverFb = 8;     // FakeCardSpec::overlay_left_on
constexpr uint8_t kPoison = 0xA5;
// Property ids.
constexpr uint32_t kConnectorCrtcId = 101;
constexpr uint32_t kCrtcModeId = 201, kCrtcActive = 202;
constexpr uint32_t kPlaneType = 300, kPlaneFbId = 301, kPlaneCrtcId = 302;
}  // namespace fake_drm

// A timing of width x height at refresh_hz (4400 x 2250 totals, the clock to match).
hal::kms::DrmModeInfo fakeMode(int width, int height, double refresh_hz, bool preferred = false);

struct FakeConnector {
  std::string name;  // e.g. "HDMI-A-1"
  hal::kms::ConnectorStatus status = hal::kms::ConnectorStatus::Connected;
  std::vector<hal::kms::DrmModeInfo> modes;
};

struct FakeCardSpec {
  std::vector<FakeConnector> connectors;  // ids 11, 12, ... in this order
  bool atomic = true;                     // DRM_CLIENT_CAP_ATOMIC accepted
  bool refuse_test_commit = false;        // TEST_ONLY commits fail with EINVAL
  bool master_elsewhere = false;          // not master; drmSetMaster fails with EBUSY
  uint32_t pitch_padding = 64;            // bytes added to each row's pitch
  int crtc_count = 1;  // CRTCs kCrtc, kCrtc + 1, ...; every encoder can drive each
  // A second primary plane (kConsolePlane, listed last) scans the console
  // out, instead of kPrimaryPlane.
  bool console_on_second_primary = false;
  // The overlay plane still shows kLeftoverFb on kCrtc (a previous DRM master's).
  bool overlay_left_on = false;
  // Flips complete at once but their events are never delivered
  // (completeFlip() returns false; deliverLateEvent() sends one).
  bool lose_flip_events = false;
};

struct AtomicCommitCall {
  std::vector<hal::kms::AtomicProperty> request;
  hal::kms::AtomicFlags flags;
  uint64_t user_data = 0;
};

struct SetCrtcCall {
  uint32_t crtc_id = 0, fb_id = 0, x = 0, y = 0;
  std::vector<uint32_t> connectors;
  std::optional<hal::kms::DrmModeInfo> mode;
};

// A flip as committed: which framebuffer, and its bytes at that moment.
struct FlipCall {
  uint32_t fb_id = 0;
  uint64_t user_data = 0;
  uint32_t width = 0, height = 0, pitch = 0;
  std::vector<uint8_t> bytes;
};

class FakeDrmDevice;

struct FakeDrmRecord {
  std::vector<std::string> calls;  // one line per call, e.g. "atomicCommit TEST_ONLY ALLOW_MODESET"
  std::vector<AtomicCommitCall> commits;  // those that succeeded, TEST_ONLY included
  std::vector<SetCrtcCall> set_crtcs;     // those that succeeded
  std::vector<FlipCall> flips;            // non-blocking flips accepted (atomic or legacy)
  int live_buffers = 0;                   // dumb buffers created and not destroyed
  int live_framebuffers = 0;
  int mapped = 0;
  bool master = false;
  FakeDrmDevice* device = nullptr;  // while it exists
  // Index of the first call starting with `prefix` at or after `from`, or -1.
  int find(const std::string& prefix, size_t from = 0) const;
};

class FakeDrmDevice final : public hal::kms::DrmDevice {
 public:
  FakeDrmDevice(std::string path, FakeCardSpec spec, std::shared_ptr<FakeDrmRecord> record);
  ~FakeDrmDevice() override;

  // Test controls.
  // Completes the flip in flight: its event becomes readable. False if none.
  bool completeFlip(int64_t timestamp_ns);
  bool flipPending() const { return pending_flip_.has_value(); }
  // Another process becomes master (we lose it), or lets go again.
  void masterTakenElsewhere(bool taken);
  void unplug(const std::string& name);
  void replug(const std::string& name, std::vector<hal::kms::DrmModeInfo> modes);
  const hal::kms::DrmCrtcInfo& crtcState(uint32_t id = fake_drm::kCrtc) const {
    return crtcs_.at(id);
  }
  const hal::kms::DrmPlaneInfo& planeState(uint32_t id) const { return planes_.at(id); }
  // The CRTC driving connector i (0 if none).
  uint32_t connectorCrtc(size_t index) const;
  // Delivers an event with this user data now, as one that arrives late.
  void deliverLateEvent(uint64_t user_data);
  int probes() const { return probes_; }

  const std::string& path() const override { return path_; }
  int fd() const override { return event_fd_.get(); }
  bool isMaster() const override { return record_->master; }
  Status setMaster() override;
  Status dropMaster() override;
  Status setClientCap(hal::kms::DrmClientCap cap, bool enable) override;
  Result<hal::kms::DrmResourceIds> resources() override;
  Result<hal::kms::DrmConnectorInfo> connector(uint32_t id, bool probe) override;
  Result<hal::kms::DrmEncoderInfo> encoder(uint32_t id) override;
  Result<hal::kms::DrmCrtcInfo> crtc(uint32_t id) override;
  Result<std::vector<uint32_t>> planes() override;
  Result<hal::kms::DrmPlaneInfo> plane(uint32_t id) override;
  Result<std::vector<hal::kms::DrmProperty>> properties(uint32_t object_id,
                                                        hal::kms::DrmObjectType type) override;
  Result<hal::kms::DumbBuffer> createDumbBuffer(uint32_t width, uint32_t height,
                                                uint32_t bpp) override;
  Result<uint8_t*> mapDumbBuffer(const hal::kms::DumbBuffer& buffer) override;
  void unmapDumbBuffer(uint8_t* data, uint64_t size) override;
  Status destroyDumbBuffer(uint32_t handle) override;
  Result<uint32_t> addFramebuffer(const hal::kms::DumbBuffer& buffer, uint32_t fourcc) override;
  Status removeFramebuffer(uint32_t fb_id) override;
  Result<uint32_t> createModeBlob(const hal::kms::DrmModeInfo& mode) override;
  Status destroyBlob(uint32_t blob_id) override;
  Status atomicCommit(const std::vector<hal::kms::AtomicProperty>& request,
                      hal::kms::AtomicFlags flags, uint64_t user_data) override;
  Status setCrtc(uint32_t crtc_id, uint32_t fb_id, uint32_t x, uint32_t y,
                 const std::vector<uint32_t>& connector_ids,
                 const std::optional<hal::kms::DrmModeInfo>& mode) override;
  Status pageFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data) override;
  Result<std::vector<hal::kms::PageFlipEvent>> readEvents() override;

 private:
  struct Buffer {
    hal::kms::DumbBuffer dumb;
    std::vector<uint8_t> memory;
  };
  Error fail(const std::string& call, const char* what) const;
  Status startFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data);
  FakeConnector* byName(const std::string& name);

  std::string path_;
  FakeCardSpec spec_;
  std::shared_ptr<FakeDrmRecord> record_;
  hal::UniqueFd event_fd_;
  bool atomic_cap_ = false;
  std::map<uint32_t, hal::kms::DrmCrtcInfo> crtcs_;
  std::map<uint32_t, hal::kms::DrmPlaneInfo> planes_;
  std::map<size_t, uint32_t> connector_crtc_;  // connector index -> CRTC
  std::map<uint32_t, Buffer> buffers_;         // by handle
  std::map<uint32_t, uint32_t> fbs_;           // fb id -> handle
  std::map<uint32_t, hal::kms::DrmModeInfo> blobs_;
  std::optional<uint64_t> pending_flip_;  // user data of the flip in flight
  std::vector<hal::kms::PageFlipEvent> ready_;
  uint32_t next_handle_ = 1, next_fb_ = 100, next_blob_ = 500;
  int probes_ = 0;
};

// Cards by path, for KmsDisplay::open(). Keeps each card's record; device()
// is the one last opened (owned by the display).
class FakeDrmCards {
 public:
  void add(const std::string& path, FakeCardSpec spec);
  hal::kms::DrmCards cards();
  FakeDrmDevice* device(const std::string& path) const;
  std::shared_ptr<FakeDrmRecord> record(const std::string& path) const;
  std::vector<std::string> opened;  // paths, in order of open()

 private:
  std::map<std::string, FakeCardSpec> specs_;
  std::map<std::string, std::shared_ptr<FakeDrmRecord>> records_;
};

}  // namespace lenslet::testing

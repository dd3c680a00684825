#include "tests/support/fake_drm_device.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <utility>

namespace lenslet::testing {

using hal::kms::AtomicFlags;
using hal::kms::AtomicProperty;
using hal::kms::ConnectorStatus;
using hal::kms::DrmClientCap;
using hal::kms::DrmConnectorInfo;
using hal::kms::DrmCrtcInfo;
using hal::kms::DrmModeInfo;
using hal::kms::DrmObjectType;
using hal::kms::DrmProperty;
using hal::kms::DumbBuffer;
using hal::kms::PageFlipEvent;
namespace ids = fake_drm;

namespace {

uint32_t connectorId(size_t index) {
  return static_cast<uint32_t>(11 + index);
}

std::string flagText(const AtomicFlags& f) {
  std::string s;
  s += f.test_only ? " TEST_ONLY" : "";
  s += f.nonblock ? " NONBLOCK" : "";
  s += f.allow_modeset ? " ALLOW_MODESET" : "";
  s += f.page_flip_event ? " PAGE_FLIP_EVENT" : "";
  return s;
}

}  // namespace

DrmModeInfo fakeMode(int width, int height, double refresh_hz, bool preferred) {
  DrmModeInfo m;
  m.hdisplay = static_cast<uint16_t>(width);
  m.vdisplay = static_cast<uint16_t>(height);
  m.htotal = 4400;
  m.vtotal = 2250;
  m.hsync_start = m.hsync_end = static_cast<uint16_t>(width);
  m.vsync_start = m.vsync_end = static_cast<uint16_t>(height);
  m.clock_khz = static_cast<uint32_t>(std::lround(4400.0 * 2250.0 * refresh_hz / 1000.0));
  m.vrefresh = static_cast<uint32_t>(std::lround(refresh_hz));
  m.type = preferred ? DrmModeInfo::kTypePreferred : 0;
  m.name = std::to_string(width) + "x" + std::to_string(height);
  return m;
}

int FakeDrmRecord::find(const std::string& prefix, size_t from) const {
  for (size_t i = from; i < calls.size(); ++i) {
    if (calls[i].rfind(prefix, 0) == 0) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

FakeDrmDevice::FakeDrmDevice(std::string path, FakeCardSpec spec,
                             std::shared_ptr<FakeDrmRecord> record)
    : path_(std::move(path)), spec_(std::move(spec)), record_(std::move(record)) {
  Result<hal::UniqueFd> fd = hal::makeEventFd();
  if (fd) {
    event_fd_ = std::move(*fd);
  }
  record_->master = !spec_.master_elsewhere;  // implicit master on open
  record_->device = this;
  for (int i = 0; i < std::max(1, spec_.crtc_count); ++i) {
    const uint32_t id = ids::kCrtc + static_cast<uint32_t>(i);
    crtcs_[id].id = id;
  }
  const uint32_t all_crtcs = (1u << crtcs_.size()) - 1;
  planes_[ids::kOverlayPlane] = {ids::kOverlayPlane, 0, 0, all_crtcs, {hal::kms::kFourccXrgb8888}};
  planes_[ids::kPrimaryPlane] = {ids::kPrimaryPlane, 0, 0, all_crtcs, {hal::kms::kFourccXrgb8888}};
  if (spec_.console_on_second_primary) {
    planes_[ids::kConsolePlane] = {
        ids::kConsolePlane, 0, 0, all_crtcs, {hal::kms::kFourccXrgb8888}};
  }
  for (size_t i = 0; i < spec_.connectors.size(); ++i) {
    const FakeConnector& c = spec_.connectors[i];
    if (c.status == ConnectorStatus::Connected && !c.modes.empty()) {
      DrmCrtcInfo& console = crtcs_.at(ids::kCrtc);
      console.fb_id = ids::kConsoleFb;
      console.mode = c.modes.front();
      connector_crtc_[i] = ids::kCrtc;
      hal::kms::DrmPlaneInfo& plane =
          planes_.at(spec_.console_on_second_primary ? ids::kConsolePlane : ids::kPrimaryPlane);
      plane.crtc_id = ids::kCrtc;
      plane.fb_id = ids::kConsoleFb;
      break;
    }
  }
  if (spec_.overlay_left_on) {
    planes_.at(ids::kOverlayPlane).crtc_id = ids::kCrtc;
    planes_.at(ids::kOverlayPlane).fb_id = ids::kLeftoverFb;
  }
}

uint32_t FakeDrmDevice::connectorCrtc(size_t index) const {
  auto it = connector_crtc_.find(index);
  return it == connector_crtc_.end() ? 0 : it->second;
}

void FakeDrmDevice::deliverLateEvent(uint64_t user_data) {
  ready_.push_back(PageFlipEvent{user_data, 1, ids::kCrtc});
  hal::signalEventFd(event_fd_.get());
}

FakeDrmDevice::~FakeDrmDevice() {
  record_->device = nullptr;
}

Error FakeDrmDevice::fail(const std::string& call, const char* what) const {
  record_->calls.push_back(call + " failed");
  return Error::device(path_ + ": " + call + ": " + what);
}

FakeConnector* FakeDrmDevice::byName(const std::string& name) {
  for (FakeConnector& c : spec_.connectors) {
    if (c.name == name) {
      return &c;
    }
  }
  return nullptr;
}

bool FakeDrmDevice::completeFlip(int64_t timestamp_ns) {
  if (!pending_flip_ || spec_.lose_flip_events) {
    return false;
  }
  ready_.push_back(PageFlipEvent{*pending_flip_, timestamp_ns, ids::kCrtc});
  pending_flip_.reset();
  hal::signalEventFd(event_fd_.get());
  return true;
}

void FakeDrmDevice::masterTakenElsewhere(bool taken) {
  spec_.master_elsewhere = taken;
  record_->master = record_->master && !taken;
}

void FakeDrmDevice::unplug(const std::string& name) {
  if (FakeConnector* c = byName(name)) {
    c->status = ConnectorStatus::Disconnected;
    c->modes.clear();
  }
}

void FakeDrmDevice::replug(const std::string& name, std::vector<DrmModeInfo> modes) {
  if (FakeConnector* c = byName(name)) {
    c->status = ConnectorStatus::Connected;
    c->modes = std::move(modes);
  }
}

Status FakeDrmDevice::setMaster() {
  if (spec_.master_elsewhere) {
    return fail("setMaster", "Device or resource busy");
  }
  record_->calls.push_back("setMaster");
  record_->master = true;
  return Ok{};
}

Status FakeDrmDevice::dropMaster() {
  record_->calls.push_back("dropMaster");
  record_->master = false;
  return Ok{};
}

Status FakeDrmDevice::setClientCap(DrmClientCap cap, bool enable) {
  const std::string call =
      std::string("setClientCap ") + (cap == DrmClientCap::Atomic ? "ATOMIC" : "UNIVERSAL_PLANES");
  if (cap == DrmClientCap::Atomic && !spec_.atomic) {
    return fail(call, "Operation not supported");
  }
  record_->calls.push_back(call);
  if (cap == DrmClientCap::Atomic) {
    atomic_cap_ = enable;
  }
  return Ok{};
}

Result<hal::kms::DrmResourceIds> FakeDrmDevice::resources() {
  hal::kms::DrmResourceIds res;
  for (const auto& [id, info] : crtcs_) {
    res.crtcs.push_back(id);
  }
  for (size_t i = 0; i < spec_.connectors.size(); ++i) {
    res.connectors.push_back(connectorId(i));
    res.encoders.push_back(ids::kEncoder + static_cast<uint32_t>(i));
  }
  return res;
}

Result<DrmConnectorInfo> FakeDrmDevice::connector(uint32_t id, bool probe) {
  probes_ += probe ? 1 : 0;
  for (size_t i = 0; i < spec_.connectors.size(); ++i) {
    if (connectorId(i) == id) {
      const FakeConnector& c = spec_.connectors[i];
      const uint32_t encoder = ids::kEncoder + static_cast<uint32_t>(i);
      return DrmConnectorInfo{
          id, c.name, c.status, c.modes, connectorCrtc(i) != 0 ? encoder : 0u, {encoder}};
    }
  }
  return fail("connector " + std::to_string(id), "No such file or directory");
}

Result<hal::kms::DrmEncoderInfo> FakeDrmDevice::encoder(uint32_t id) {
  if (id < ids::kEncoder || id >= ids::kEncoder + spec_.connectors.size()) {
    return fail("encoder", "No such file or directory");
  }
  return hal::kms::DrmEncoderInfo{id, connectorCrtc(id - ids::kEncoder), (1u << crtcs_.size()) - 1};
}

Result<DrmCrtcInfo> FakeDrmDevice::crtc(uint32_t id) {
  if (crtcs_.count(id) == 0) {
    return fail("crtc", "No such file or directory");
  }
  record_->calls.push_back("getCrtc " + std::to_string(id));
  return crtcs_.at(id);
}

Result<std::vector<uint32_t>> FakeDrmDevice::planes() {
  std::vector<uint32_t> ids;
  for (const auto& [id, info] : planes_) {
    ids.push_back(id);
  }
  return ids;
}

Result<hal::kms::DrmPlaneInfo> FakeDrmDevice::plane(uint32_t id) {
  if (planes_.count(id) == 0) {
    return fail("plane", "No such file or directory");
  }
  return planes_.at(id);
}

Result<std::vector<DrmProperty>> FakeDrmDevice::properties(uint32_t object_id, DrmObjectType type) {
  switch (type) {
    case DrmObjectType::Connector:
      return std::vector<DrmProperty>{{ids::kConnectorCrtcId, "CRTC_ID", 0}};
    case DrmObjectType::Crtc:
      return std::vector<DrmProperty>{{ids::kCrtcModeId, "MODE_ID", 0},
                                      {ids::kCrtcActive, "ACTIVE", 0}};
    case DrmObjectType::Plane:
      break;
  }
  std::vector<DrmProperty> props{
      {ids::kPlaneType, "type", object_id != ids::kOverlayPlane ? hal::kms::kPlaneTypePrimary : 0},
      {ids::kPlaneFbId, "FB_ID", 0},
      {ids::kPlaneCrtcId, "CRTC_ID", 0}};
  uint32_t next = 303;
  for (const char* name :
       {"SRC_X", "SRC_Y", "SRC_W", "SRC_H", "CRTC_X", "CRTC_Y", "CRTC_W", "CRTC_H"}) {
    props.push_back({next++, name, 0});
  }
  return props;
}

Result<DumbBuffer> FakeDrmDevice::createDumbBuffer(uint32_t width, uint32_t height, uint32_t bpp) {
  if (bpp != 32) {
    return fail("createDumbBuffer", "Invalid argument");
  }
  const uint32_t pitch = (width * 4 + 63) / 64 * 64 + spec_.pitch_padding;
  DumbBuffer dumb{next_handle_++, width, height, pitch, uint64_t{pitch} * height};
  buffers_[dumb.handle] = Buffer{dumb, std::vector<uint8_t>(dumb.size, ids::kPoison)};
  ++record_->live_buffers;
  record_->calls.push_back("createDumbBuffer");
  return dumb;
}

Result<uint8_t*> FakeDrmDevice::mapDumbBuffer(const DumbBuffer& buffer) {
  auto it = buffers_.find(buffer.handle);
  if (it == buffers_.end()) {
    return fail("mapDumbBuffer", "No such file or directory");
  }
  ++record_->mapped;
  return it->second.memory.data();
}

void FakeDrmDevice::unmapDumbBuffer(uint8_t* /*data*/, uint64_t /*size*/) {
  --record_->mapped;
}

Status FakeDrmDevice::destroyDumbBuffer(uint32_t handle) {
  if (buffers_.erase(handle) == 0) {
    return fail("destroyDumbBuffer", "No such file or directory");
  }
  --record_->live_buffers;
  record_->calls.push_back("destroyDumbBuffer");
  return Ok{};
}

Result<uint32_t> FakeDrmDevice::addFramebuffer(const DumbBuffer& buffer, uint32_t fourcc) {
  if (fourcc != hal::kms::kFourccXrgb8888 || buffers_.count(buffer.handle) == 0) {
    return fail("addFramebuffer", "Invalid argument");
  }
  const uint32_t fb = next_fb_++;
  fbs_[fb] = buffer.handle;
  ++record_->live_framebuffers;
  record_->calls.push_back("addFramebuffer " + std::to_string(fb));
  return fb;
}

Status FakeDrmDevice::removeFramebuffer(uint32_t fb_id) {
  if (fbs_.erase(fb_id) == 0) {
    return fail("removeFramebuffer", "No such file or directory");
  }
  --record_->live_framebuffers;
  record_->calls.push_back("removeFramebuffer " + std::to_string(fb_id));
  return Ok{};
}

Result<uint32_t> FakeDrmDevice::createModeBlob(const DrmModeInfo& mode) {
  const uint32_t id = next_blob_++;
  blobs_[id] = mode;
  return id;
}

Status FakeDrmDevice::destroyBlob(uint32_t blob_id) {
  if (blobs_.erase(blob_id) == 0) {
    return fail("destroyBlob", "No such file or directory");
  }
  return Ok{};
}

Status FakeDrmDevice::startFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data) {
  auto fb = fbs_.find(fb_id);
  if (fb == fbs_.end()) {
    return Error::device(path_ + ": flip: no framebuffer " + std::to_string(fb_id));
  }
  Buffer& buffer = buffers_.at(fb->second);
  record_->flips.push_back(FlipCall{fb_id, user_data, buffer.dumb.width, buffer.dumb.height,
                                    buffer.dumb.pitch, buffer.memory});
  std::fill(buffer.memory.begin(), buffer.memory.end(), ids::kPoison);
  if (!spec_.lose_flip_events) {
    pending_flip_ = user_data;
  }
  crtcs_.at(crtc_id).fb_id = fb_id;
  return Ok{};
}

Status FakeDrmDevice::atomicCommit(const std::vector<AtomicProperty>& request, AtomicFlags flags,
                                   uint64_t user_data) {
  std::string call = "atomicCommit" + flagText(flags);
  if (flags.page_flip_event) {
    call += ' ';
    call += std::to_string(user_data);
  }
  if (!atomic_cap_) {
    return fail(call, "Operation not supported");
  }
  if (!record_->master) {
    return fail(call, "Permission denied");
  }
  if (flags.test_only && spec_.refuse_test_commit) {
    return fail(call, "Invalid argument");
  }
  if (pending_flip_ && flags.nonblock) {
    return fail(call, "Device or resource busy");  // one commit in flight, as the kernel says
  }
  if (flags.page_flip_event && !flags.nonblock) {
    return fail(call, "Invalid argument (a blocking commit here wants no flip event)");
  }
  record_->calls.push_back(call);
  record_->commits.push_back(AtomicCommitCall{request, flags, user_data});
  if (flags.test_only) {
    return Ok{};
  }
  // The framebuffer shown, and on which CRTC: the request's first plane
  // with a framebuffer (the display's primary plane).
  std::optional<uint32_t> fb;
  uint32_t fb_plane = 0;
  for (const AtomicProperty& p : request) {
    if (crtcs_.count(p.object_id) != 0 && p.property_id == ids::kCrtcModeId) {
      DrmCrtcInfo& c = crtcs_.at(p.object_id);
      if (p.value == 0) {
        c.mode.reset();
        c.fb_id = 0;
      } else {
        c.mode = blobs_.at(static_cast<uint32_t>(p.value));
      }
    }
    if (planes_.count(p.object_id) != 0 && p.property_id == ids::kPlaneFbId) {
      planes_.at(p.object_id).fb_id = static_cast<uint32_t>(p.value);
      if (!fb && p.value != 0) {
        fb = static_cast<uint32_t>(p.value);
        fb_plane = p.object_id;
      }
    }
    if (planes_.count(p.object_id) != 0 && p.property_id == ids::kPlaneCrtcId) {
      planes_.at(p.object_id).crtc_id = static_cast<uint32_t>(p.value);
    }
    if (p.property_id == ids::kConnectorCrtcId && p.object_id >= connectorId(0) &&
        p.object_id < connectorId(spec_.connectors.size())) {
      const size_t index = p.object_id - connectorId(0);
      if (p.value == 0) {
        connector_crtc_.erase(index);
      } else {
        connector_crtc_[index] = static_cast<uint32_t>(p.value);
      }
    }
  }
  if (fb) {
    const uint32_t on =
        planes_.at(fb_plane).crtc_id != 0 ? planes_.at(fb_plane).crtc_id : ids::kCrtc;
    if (flags.page_flip_event) {
      return startFlip(on, *fb, user_data);
    }
    crtcs_.at(on).fb_id = *fb;
  }
  return Ok{};
}

Status FakeDrmDevice::setCrtc(uint32_t crtc_id, uint32_t fb_id, uint32_t x, uint32_t y,
                              const std::vector<uint32_t>& connector_ids,
                              const std::optional<DrmModeInfo>& mode) {
  const std::string call = "setCrtc fb " + std::to_string(fb_id);
  if (!record_->master) {
    return fail(call, "Permission denied");
  }
  if (crtcs_.count(crtc_id) == 0) {
    return fail(call, "No such file or directory");
  }
  record_->calls.push_back(call);
  record_->set_crtcs.push_back(SetCrtcCall{crtc_id, fb_id, x, y, connector_ids, mode});
  DrmCrtcInfo& c = crtcs_.at(crtc_id);
  c.fb_id = fb_id;
  c.x = x;
  c.y = y;
  c.mode = mode;
  for (auto it = connector_crtc_.begin(); it != connector_crtc_.end();) {
    it = it->second == crtc_id ? connector_crtc_.erase(it) : std::next(it);
  }
  for (uint32_t id : connector_ids) {
    connector_crtc_[id - connectorId(0)] = crtc_id;
  }
  return Ok{};
}

Status FakeDrmDevice::pageFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data) {
  const std::string call = "pageFlip " + std::to_string(user_data);
  if (!record_->master) {
    return fail(call, "Permission denied");
  }
  if (crtcs_.count(crtc_id) == 0 || !crtcs_.at(crtc_id).mode) {
    return fail(call, "Invalid argument");
  }
  if (pending_flip_) {
    return fail(call, "Device or resource busy");
  }
  record_->calls.push_back(call);
  return startFlip(crtc_id, fb_id, user_data);
}

Result<std::vector<PageFlipEvent>> FakeDrmDevice::readEvents() {
  hal::drainEventFd(event_fd_.get());
  return std::exchange(ready_, {});
}

void FakeDrmCards::add(const std::string& path, FakeCardSpec spec) {
  specs_[path] = std::move(spec);
  records_[path] = std::make_shared<FakeDrmRecord>();
}

hal::kms::DrmCards FakeDrmCards::cards() {
  hal::kms::DrmCards cards;
  cards.list = [this] {
    std::vector<std::string> paths;
    for (const auto& [path, spec] : specs_) {
      paths.push_back(path);
    }
    return paths;
  };
  cards.open = [this](const std::string& path) -> Result<std::unique_ptr<hal::kms::DrmDevice>> {
    auto it = specs_.find(path);
    if (it == specs_.end()) {
      return Error::device(path + ": cannot open: No such file or directory");
    }
    opened.push_back(path);
    return std::unique_ptr<hal::kms::DrmDevice>(
        std::make_unique<FakeDrmDevice>(path, it->second, records_.at(path)));
  };
  return cards;
}

FakeDrmDevice* FakeDrmCards::device(const std::string& path) const {
  return records_.at(path)->device;
}

std::shared_ptr<FakeDrmRecord> FakeDrmCards::record(const std::string& path) const {
  return records_.at(path);
}

}  // namespace lenslet::testing

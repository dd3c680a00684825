#include "hal/kms/libdrm_device.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <poll.h>
#include <sys/mman.h>
#include <xf86drm.h>
#include <xf86drmMode.h>

#include "hal/unique_handle.h"

namespace lenslet::hal::kms {
namespace {

using ResourcesPtr = UniqueHandle<drmModeRes, drmModeFreeResources>;
using ConnectorPtr = UniqueHandle<drmModeConnector, drmModeFreeConnector>;
using EncoderPtr = UniqueHandle<drmModeEncoder, drmModeFreeEncoder>;
using CrtcPtr = UniqueHandle<drmModeCrtc, drmModeFreeCrtc>;
using PlaneResourcesPtr = UniqueHandle<drmModePlaneRes, drmModeFreePlaneResources>;
using PlanePtr = UniqueHandle<drmModePlane, drmModeFreePlane>;
using ObjectPropertiesPtr = UniqueHandle<drmModeObjectProperties, drmModeFreeObjectProperties>;
using PropertyPtr = UniqueHandle<drmModePropertyRes, drmModeFreeProperty>;
using AtomicReqPtr = UniqueHandle<drmModeAtomicReq, drmModeAtomicFree>;

// libdrm returns either -1 with errno set (drmIoctl) or -errno (the drmMode* wrappers).
int errnoOf(int ret) {
  return ret == -1 ? errno : -ret;
}

DrmModeInfo fromDrm(const drmModeModeInfo& m) {
  DrmModeInfo mode;
  mode.clock_khz = m.clock;
  mode.hdisplay = m.hdisplay;
  mode.hsync_start = m.hsync_start;
  mode.hsync_end = m.hsync_end;
  mode.htotal = m.htotal;
  mode.hskew = m.hskew;
  mode.vdisplay = m.vdisplay;
  mode.vsync_start = m.vsync_start;
  mode.vsync_end = m.vsync_end;
  mode.vtotal = m.vtotal;
  mode.vscan = m.vscan;
  mode.vrefresh = m.vrefresh;
  mode.flags = m.flags;
  mode.type = m.type;
  mode.name.assign(m.name, strnlen(m.name, sizeof m.name));
  return mode;
}

drmModeModeInfo toDrm(const DrmModeInfo& mode) {
  drmModeModeInfo m{};
  m.clock = mode.clock_khz;
  m.hdisplay = mode.hdisplay;
  m.hsync_start = mode.hsync_start;
  m.hsync_end = mode.hsync_end;
  m.htotal = mode.htotal;
  m.hskew = mode.hskew;
  m.vdisplay = mode.vdisplay;
  m.vsync_start = mode.vsync_start;
  m.vsync_end = mode.vsync_end;
  m.vtotal = mode.vtotal;
  m.vscan = mode.vscan;
  m.vrefresh = mode.vrefresh;
  m.flags = mode.flags;
  m.type = mode.type;
  const size_t n = std::min(mode.name.size(), sizeof m.name - 1);
  std::memcpy(m.name, mode.name.data(), n);
  return m;
}

ConnectorStatus fromDrm(drmModeConnection connection) {
  switch (connection) {
    case DRM_MODE_CONNECTED:
      return ConnectorStatus::Connected;
    case DRM_MODE_DISCONNECTED:
      return ConnectorStatus::Disconnected;
    default:
      return ConnectorStatus::Unknown;
  }
}

uint32_t objectType(DrmObjectType type) {
  switch (type) {
    case DrmObjectType::Connector:
      return DRM_MODE_OBJECT_CONNECTOR;
    case DrmObjectType::Crtc:
      return DRM_MODE_OBJECT_CRTC;
    case DrmObjectType::Plane:
      return DRM_MODE_OBJECT_PLANE;
  }
  return DRM_MODE_OBJECT_ANY;
}

std::vector<uint32_t> ids(const uint32_t* data, int count) {
  return count > 0 ? std::vector<uint32_t>(data, data + count) : std::vector<uint32_t>{};
}

// The card number of "/dev/dri/cardN", or -1.
int cardNumber(const std::string& name) {
  if (name.rfind("card", 0) != 0 || name.size() == 4 ||
      !std::all_of(name.begin() + 4, name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return -1;
  }
  return std::stoi(name.substr(4));
}

// drmHandleEvent's callbacks have no context argument of their own (their
// user_data is the commit's, our frame sequence), so the events being
// collected on this thread are reached through this pointer.
thread_local std::vector<PageFlipEvent>* t_flip_sink = nullptr;

void onPageFlip(int /*fd*/, unsigned int /*sequence*/, unsigned int tv_sec, unsigned int tv_usec,
                unsigned int crtc_id, void* user_data) {
  if (t_flip_sink != nullptr) {
    t_flip_sink->push_back(PageFlipEvent{
        static_cast<uint64_t>(reinterpret_cast<uintptr_t>(user_data)),
        static_cast<int64_t>(tv_sec) * 1'000'000'000 + static_cast<int64_t>(tv_usec) * 1'000,
        crtc_id});
  }
}

}  // namespace

Error LibdrmDevice::failure(const char* call, int err) const {
  return Error::device(path_ + ": " + call + ": " + std::strerror(err));
}

Result<std::unique_ptr<DrmDevice>> LibdrmDevice::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) {
    return Error::device(path + ": cannot open: " + std::strerror(errno));
  }
  return std::unique_ptr<DrmDevice>(new LibdrmDevice(path, UniqueFd(fd)));
}

std::vector<std::string> LibdrmDevice::listCards() {
  std::vector<std::pair<int, std::string>> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/dri", ec)) {
    const int n = cardNumber(entry.path().filename().string());
    if (n >= 0) {
      found.emplace_back(n, entry.path().string());
    }
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> paths;
  for (auto& [n, path] : found) {
    paths.push_back(std::move(path));
  }
  return paths;
}

DrmCards LibdrmDevice::cards() {
  return DrmCards{&LibdrmDevice::listCards, &LibdrmDevice::open};
}

bool LibdrmDevice::isMaster() const {
  return drmIsMaster(fd_.get()) != 0;
}

Status LibdrmDevice::setMaster() {
  if (const int ret = drmSetMaster(fd_.get()); ret != 0) {
    return failure("drmSetMaster", errnoOf(ret));
  }
  return Ok{};
}

Status LibdrmDevice::dropMaster() {
  if (const int ret = drmDropMaster(fd_.get()); ret != 0) {
    return failure("drmDropMaster", errnoOf(ret));
  }
  return Ok{};
}

Status LibdrmDevice::setClientCap(DrmClientCap cap, bool enable) {
  const uint64_t which =
      cap == DrmClientCap::Atomic ? DRM_CLIENT_CAP_ATOMIC : DRM_CLIENT_CAP_UNIVERSAL_PLANES;
  if (const int ret = drmSetClientCap(fd_.get(), which, enable ? 1 : 0); ret != 0) {
    return failure(cap == DrmClientCap::Atomic ? "drmSetClientCap(ATOMIC)"
                                               : "drmSetClientCap(UNIVERSAL_PLANES)",
                   errnoOf(ret));
  }
  return Ok{};
}

Result<DrmResourceIds> LibdrmDevice::resources() {
  const ResourcesPtr res(drmModeGetResources(fd_.get()));
  if (!res) {
    return failure("drmModeGetResources", errno);
  }
  return DrmResourceIds{ids(res->crtcs, res->count_crtcs), ids(res->encoders, res->count_encoders),
                        ids(res->connectors, res->count_connectors)};
}

Result<DrmConnectorInfo> LibdrmDevice::connector(uint32_t id, bool probe) {
  const ConnectorPtr c(probe ? drmModeGetConnector(fd_.get(), id)
                             : drmModeGetConnectorCurrent(fd_.get(), id));
  if (!c) {
    return failure("drmModeGetConnector", errno);
  }
  DrmConnectorInfo info;
  info.id = c->connector_id;
  const char* type = drmModeGetConnectorTypeName(c->connector_type);
  info.name =
      std::string(type != nullptr ? type : "Unknown") + "-" + std::to_string(c->connector_type_id);
  info.status = fromDrm(c->connection);
  for (int i = 0; i < c->count_modes; ++i) {
    info.modes.push_back(fromDrm(c->modes[i]));
  }
  info.encoder_id = c->encoder_id;
  info.encoder_ids = ids(c->encoders, c->count_encoders);
  return info;
}

Result<DrmEncoderInfo> LibdrmDevice::encoder(uint32_t id) {
  const EncoderPtr e(drmModeGetEncoder(fd_.get(), id));
  if (!e) {
    return failure("drmModeGetEncoder", errno);
  }
  return DrmEncoderInfo{e->encoder_id, e->crtc_id, e->possible_crtcs};
}

Result<DrmCrtcInfo> LibdrmDevice::crtc(uint32_t id) {
  const CrtcPtr c(drmModeGetCrtc(fd_.get(), id));
  if (!c) {
    return failure("drmModeGetCrtc", errno);
  }
  DrmCrtcInfo info{c->crtc_id, c->buffer_id, c->x, c->y, std::nullopt};
  if (c->mode_valid != 0) {
    info.mode = fromDrm(c->mode);
  }
  return info;
}

Result<std::vector<uint32_t>> LibdrmDevice::planes() {
  const PlaneResourcesPtr res(drmModeGetPlaneResources(fd_.get()));
  if (!res) {
    return failure("drmModeGetPlaneResources", errno);
  }
  return ids(res->planes, static_cast<int>(res->count_planes));
}

Result<DrmPlaneInfo> LibdrmDevice::plane(uint32_t id) {
  const PlanePtr p(drmModeGetPlane(fd_.get(), id));
  if (!p) {
    return failure("drmModeGetPlane", errno);
  }
  return DrmPlaneInfo{p->plane_id, p->crtc_id, p->fb_id, p->possible_crtcs,
                      ids(p->formats, static_cast<int>(p->count_formats))};
}

Result<std::vector<DrmProperty>> LibdrmDevice::properties(uint32_t object_id, DrmObjectType type) {
  const ObjectPropertiesPtr props(
      drmModeObjectGetProperties(fd_.get(), object_id, objectType(type)));
  if (!props) {
    return failure("drmModeObjectGetProperties", errno);
  }
  std::vector<DrmProperty> list;
  for (uint32_t i = 0; i < props->count_props; ++i) {
    const PropertyPtr p(drmModeGetProperty(fd_.get(), props->props[i]));
    if (!p) {
      return failure("drmModeGetProperty", errno);
    }
    list.push_back({p->prop_id, std::string(p->name, strnlen(p->name, sizeof p->name)),
                    props->prop_values[i]});
  }
  return list;
}

Result<DumbBuffer> LibdrmDevice::createDumbBuffer(uint32_t width, uint32_t height, uint32_t bpp) {
  DumbBuffer buffer{0, width, height, 0, 0};
  if (const int ret = drmModeCreateDumbBuffer(fd_.get(), width, height, bpp, 0, &buffer.handle,
                                              &buffer.pitch, &buffer.size);
      ret != 0) {
    return failure("drmModeCreateDumbBuffer", errnoOf(ret));
  }
  return buffer;
}

Result<uint8_t*> LibdrmDevice::mapDumbBuffer(const DumbBuffer& buffer) {
  uint64_t offset = 0;
  if (const int ret = drmModeMapDumbBuffer(fd_.get(), buffer.handle, &offset); ret != 0) {
    return failure("drmModeMapDumbBuffer", errnoOf(ret));
  }
  // The display only writes here: mapped dumb memory is often write-combined.
  void* data = mmap(nullptr, buffer.size, PROT_READ | PROT_WRITE, MAP_SHARED, fd_.get(),
                    static_cast<off_t>(offset));
  if (data == MAP_FAILED) {
    return failure("mmap of a dumb buffer", errno);
  }
  return static_cast<uint8_t*>(data);
}

void LibdrmDevice::unmapDumbBuffer(uint8_t* data, uint64_t size) {
  if (data != nullptr) {
    munmap(data, size);
  }
}

Status LibdrmDevice::destroyDumbBuffer(uint32_t handle) {
  if (const int ret = drmModeDestroyDumbBuffer(fd_.get(), handle); ret != 0) {
    return failure("drmModeDestroyDumbBuffer", errnoOf(ret));
  }
  return Ok{};
}

Result<uint32_t> LibdrmDevice::addFramebuffer(const DumbBuffer& buffer, uint32_t fourcc) {
  const uint32_t handles[4] = {buffer.handle, 0, 0, 0};
  const uint32_t pitches[4] = {buffer.pitch, 0, 0, 0};
  const uint32_t offsets[4] = {0, 0, 0, 0};
  uint32_t fb_id = 0;
  if (const int ret = drmModeAddFB2(fd_.get(), buffer.width, buffer.height, fourcc, handles,
                                    pitches, offsets, &fb_id, 0);
      ret != 0) {
    return failure("drmModeAddFB2", errnoOf(ret));
  }
  return fb_id;
}

Status LibdrmDevice::removeFramebuffer(uint32_t fb_id) {
  if (const int ret = drmModeRmFB(fd_.get(), fb_id); ret != 0) {
    return failure("drmModeRmFB", errnoOf(ret));
  }
  return Ok{};
}

Result<uint32_t> LibdrmDevice::createModeBlob(const DrmModeInfo& mode) {
  const drmModeModeInfo m = toDrm(mode);
  uint32_t blob_id = 0;
  if (const int ret = drmModeCreatePropertyBlob(fd_.get(), &m, sizeof m, &blob_id); ret != 0) {
    return failure("drmModeCreatePropertyBlob", errnoOf(ret));
  }
  return blob_id;
}

Status LibdrmDevice::destroyBlob(uint32_t blob_id) {
  if (const int ret = drmModeDestroyPropertyBlob(fd_.get(), blob_id); ret != 0) {
    return failure("drmModeDestroyPropertyBlob", errnoOf(ret));
  }
  return Ok{};
}

Status LibdrmDevice::atomicCommit(const std::vector<AtomicProperty>& request, AtomicFlags flags,
                                  uint64_t user_data) {
  const AtomicReqPtr req(drmModeAtomicAlloc());
  if (!req) {
    return failure("drmModeAtomicAlloc", ENOMEM);
  }
  for (const AtomicProperty& p : request) {
    if (const int ret = drmModeAtomicAddProperty(req.get(), p.object_id, p.property_id, p.value);
        ret < 0) {
      return failure("drmModeAtomicAddProperty", errnoOf(ret));
    }
  }
  uint32_t bits = 0;
  bits |= flags.test_only ? DRM_MODE_ATOMIC_TEST_ONLY : 0u;
  bits |= flags.nonblock ? DRM_MODE_ATOMIC_NONBLOCK : 0u;
  bits |= flags.allow_modeset ? DRM_MODE_ATOMIC_ALLOW_MODESET : 0u;
  bits |= flags.page_flip_event ? DRM_MODE_PAGE_FLIP_EVENT : 0u;
  // The kernel hands user_data back in the flip event as a plain 64-bit
  // value; we pass an integer (the frame sequence), never an address.
  void* data = reinterpret_cast<void*>(static_cast<uintptr_t>(user_data));
  if (const int ret = drmModeAtomicCommit(fd_.get(), req.get(), bits, data); ret != 0) {
    return failure(flags.test_only ? "drmModeAtomicCommit(TEST_ONLY)" : "drmModeAtomicCommit",
                   errnoOf(ret));
  }
  return Ok{};
}

Status LibdrmDevice::setCrtc(uint32_t crtc_id, uint32_t fb_id, uint32_t x, uint32_t y,
                             const std::vector<uint32_t>& connector_ids,
                             const std::optional<DrmModeInfo>& mode) {
  std::vector<uint32_t> connectors = connector_ids;
  drmModeModeInfo m{};
  if (mode) {
    m = toDrm(*mode);
  }
  if (const int ret = drmModeSetCrtc(fd_.get(), crtc_id, fb_id, x, y, connectors.data(),
                                     static_cast<int>(connectors.size()), mode ? &m : nullptr);
      ret != 0) {
    return failure("drmModeSetCrtc", errnoOf(ret));
  }
  return Ok{};
}

Status LibdrmDevice::pageFlip(uint32_t crtc_id, uint32_t fb_id, uint64_t user_data) {
  void* data = reinterpret_cast<void*>(static_cast<uintptr_t>(user_data));
  if (const int ret = drmModePageFlip(fd_.get(), crtc_id, fb_id, DRM_MODE_PAGE_FLIP_EVENT, data);
      ret != 0) {
    return failure("drmModePageFlip", errnoOf(ret));
  }
  return Ok{};
}

Result<std::vector<PageFlipEvent>> LibdrmDevice::readEvents() {
  std::vector<PageFlipEvent> events;
  // drmHandleEvent reads the fd with a blocking read(); only call it when
  // poll says something is there.
  pollfd pfd{fd_.get(), POLLIN, 0};
  while (::poll(&pfd, 1, 0) > 0 && (pfd.revents & POLLIN) != 0) {
    drmEventContext ctx{};
    ctx.version = 3;  // has page_flip_handler2
    ctx.page_flip_handler2 = &onPageFlip;
    t_flip_sink = &events;
    const int ret = drmHandleEvent(fd_.get(), &ctx);
    t_flip_sink = nullptr;
    if (ret != 0) {
      return failure("drmHandleEvent", errno);
    }
    pfd.revents = 0;
  }
  return events;
}

}  // namespace lenslet::hal::kms

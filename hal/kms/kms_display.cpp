#include "hal/kms/kms_display.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <poll.h>

#include "hal/log.h"
#include "hal/settings_reader.h"

namespace lenslet::hal::kms {

LENSLET_LOG_DEFINE_CATEGORY(Kms, "kms")

namespace {

void kmsWarning(const std::string& message) {
  logMessage(logKms(), LogLevel::Warning, message);
}
void kmsInfo(const std::string& message) {
  logMessage(logKms(), LogLevel::Info, message);
}

constexpr size_t kBufferCount = 3;
constexpr int kFlipWaitMs = 100;  // at unplug, modeset and shutdown: a few vblanks

const char* statusName(ConnectorStatus status) {
  switch (status) {
    case ConnectorStatus::Connected:
      return "connected";
    case ConnectorStatus::Disconnected:
      return "disconnected";
    case ConnectorStatus::Unknown:
      break;
  }
  return "status unknown";
}

// The connector's progressive modes, one per name (the first timing wins;
// preferred if any timing of that name is).
std::vector<DisplayMode> displayModes(const DrmConnectorInfo& connector) {
  std::vector<DisplayMode> list;
  for (const DrmModeInfo& m : connector.modes) {
    if (m.interlaced()) {
      continue;
    }
    const double hz = m.refreshHz();
    const std::string name = modeName(m.hdisplay, m.vdisplay, hz);
    bool seen = false;
    for (DisplayMode& d : list) {
      if (d.name == name) {
        d.preferred = d.preferred || m.preferred();
        seen = true;
      }
    }
    if (!seen) {
      list.push_back({m.hdisplay, m.vdisplay, hz, name, m.preferred()});
    }
  }
  return list;
}

std::string modeList(const std::vector<DisplayMode>& modes) {
  std::string list;
  for (const DisplayMode& m : modes) {
    list += (list.empty() ? "" : ", ") + m.name + (m.preferred ? " (preferred)" : "");
  }
  return list.empty() ? "none" : list;
}

std::string connectorList(const std::vector<DrmConnectorInfo>& connectors) {
  std::string list;
  for (const DrmConnectorInfo& c : connectors) {
    list += (list.empty() ? "" : ", ") + c.name + " (" + statusName(c.status) + ")";
  }
  return list.empty() ? "none" : list;
}

// The requested mode among `modes`: exact refresh when given, else the
// preferred timing of that size, else its first.
const DisplayMode* pickMode(const std::vector<DisplayMode>& modes, const ModeRequest& request) {
  const DisplayMode* first = nullptr;
  for (const DisplayMode& m : modes) {
    if (m.width != request.width || m.height != request.height) {
      continue;
    }
    if (request.refresh_hz > 0) {
      if (std::fabs(m.refresh_hz - request.refresh_hz) < 0.01) {
        return &m;
      }
      continue;
    }
    if (m.preferred) {
      return &m;
    }
    first = first != nullptr ? first : &m;
  }
  return first;
}

const DisplayMode* preferredMode(const std::vector<DisplayMode>& modes) {
  for (const DisplayMode& m : modes) {
    if (m.preferred) {
      return &m;
    }
  }
  return modes.empty() ? nullptr : &modes.front();
}

std::optional<uint32_t> propertyId(const std::vector<DrmProperty>& props, const char* name) {
  for (const DrmProperty& p : props) {
    if (p.name == name) {
      return p.id;
    }
  }
  return std::nullopt;
}

bool usable(const DrmConnectorInfo& c) {
  return c.status == ConnectorStatus::Connected && !displayModes(c).empty();
}

}  // namespace

std::optional<ModeRequest> parseModeRequest(const std::string& text) {
  ModeRequest request;
  const char* p = text.data();
  const char* end = text.data() + text.size();
  auto [after_w, ew] = std::from_chars(p, end, request.width);
  if (ew != std::errc() || after_w == end || *after_w != 'x') {
    return std::nullopt;
  }
  auto [after_h, eh] = std::from_chars(after_w + 1, end, request.height);
  if (eh != std::errc() || request.width <= 0 || request.height <= 0) {
    return std::nullopt;
  }
  if (after_h == end) {
    return request;
  }
  if (*after_h != '@') {
    return std::nullopt;
  }
  auto [after_r, er] = std::from_chars(after_h + 1, end, request.refresh_hz);
  if (er != std::errc() || after_r != end || !(request.refresh_hz > 0)) {
    return std::nullopt;
  }
  return request;
}

KmsDisplay::KmsDisplay(KmsOptions options, std::unique_ptr<DrmDevice> device,
                       DrmConnectorInfo connector)
    : options_(std::move(options)), device_(std::move(device)), connector_(std::move(connector)) {}

Result<std::unique_ptr<KmsDisplay>> KmsDisplay::open(KmsOptions options, const DrmCards& cards) {
  const bool auto_card = options.card.empty();
  const std::vector<std::string> paths =
      auto_card ? cards.list() : std::vector<std::string>{options.card};
  if (paths.empty()) {
    return Error::device("kms: no DRM card (/dev/dri/card*)");
  }
  std::string tried;
  for (const std::string& path : paths) {
    // A card that does not do: an Error if it was named, else note it and try the next.
    Error problem;
    Result<std::unique_ptr<DrmDevice>> device = cards.open(path);
    if (!device) {
      problem = device.error();
    } else if (Result<DrmResourceIds> res = (*device)->resources(); !res) {
      problem = res.error();
    } else {
      std::vector<DrmConnectorInfo> connectors;
      for (uint32_t id : res->connectors) {
        Result<DrmConnectorInfo> c = (*device)->connector(id, true);
        if (!c) {
          kmsWarning(c.error().message + ", ignoring that connector");
          continue;
        }
        kmsInfo(path + ": " + c->name + " " + statusName(c->status) +
                (c->status == ConnectorStatus::Connected ? ", modes: " + modeList(displayModes(*c))
                                                         : ""));
        connectors.push_back(std::move(*c));
      }
      const DrmConnectorInfo* chosen = nullptr;
      for (const DrmConnectorInfo& c : connectors) {
        if (options.connector.empty() ? usable(c) : c.name == options.connector) {
          chosen = &c;
          break;
        }
      }
      if (chosen == nullptr) {
        problem.message =
            path + ": " +
            (options.connector.empty() ? std::string("no connected connector with modes")
                                       : "no connector \"" + options.connector + "\"") +
            "; connectors: " + connectorList(connectors);
      } else if (!usable(*chosen)) {
        problem.message =
            path + ": connector " + chosen->name + " is " + statusName(chosen->status) +
            (chosen->status == ConnectorStatus::Connected ? " but offers no modes" : "");
      } else {
        std::unique_ptr<KmsDisplay> display(
            new KmsDisplay(std::move(options), std::move(*device), *chosen));
        if (Status status = display->setUp(); !status) {
          return status.error();
        }
        return display;
      }
    }
    if (!auto_card) {
      return problem;
    }
    tried += (tried.empty() ? "" : "; ") + problem.message;
  }
  return Error::device("kms: no card with a usable connector: " + tried);
}

Status KmsDisplay::setUp() {
  if (Status status = ensureMaster(); !status) {
    return status;
  }
  if (Status status = chooseCrtc(); !status) {
    return status;
  }
  if (Result<DrmCrtcInfo> saved = device_->crtc(crtc_id_); saved) {
    saved_crtc_ = *saved;
  } else {
    kmsWarning(saved.error().message + "; the console will not be restored at exit");
  }
  std::string why_legacy;
  if (options_.force_legacy) {
    why_legacy = "force_legacy is set";
  } else if (Status caps = device_->setClientCap(DrmClientCap::UniversalPlanes, true); !caps) {
    why_legacy = caps.error().message;
  } else if (Status atomic = device_->setClientCap(DrmClientCap::Atomic, true); !atomic) {
    why_legacy = atomic.error().message;
  } else if (Status ready = prepareAtomic(); !ready) {
    why_legacy = ready.error().message;
  }
  atomic_ = why_legacy.empty();
  kmsInfo(where() + ": " +
          (atomic_ ? std::string("atomic modesetting")
                   : "legacy modesetting (atomic not used: " + why_legacy + ")"));

  const std::vector<DisplayMode> offered = modes();
  const DisplayMode* mode = nullptr;
  if (options_.mode.empty()) {
    mode = preferredMode(offered);
  } else if (const std::optional<ModeRequest> request = parseModeRequest(options_.mode)) {
    mode = pickMode(offered, *request);
  } else {
    return Error::configuration(where() + ": mode \"" + options_.mode +
                                "\" does not read WxH or WxH@R");
  }
  if (mode == nullptr) {
    return Error::device(where() + ": no mode " + options_.mode +
                         "; offered: " + modeList(offered));
  }
  return setMode(*mode);
}

std::string KmsDisplay::where() const {
  return device_->path() + " " + connector_.name;
}

Status KmsDisplay::ensureMaster() {
  if (device_->isMaster() || device_->setMaster()) {
    return Ok{};
  }
  return Error::device(
      device_->path() +
      ": another process holds DRM master (a desktop or another lensletd?); will retry");
}

Status KmsDisplay::chooseCrtc() {
  Result<DrmResourceIds> res = device_->resources();
  if (!res) {
    return res.error();
  }
  const std::vector<uint32_t>& crtcs = res->crtcs;
  // The CRTC already driving the connector (the console's).
  if (connector_.encoder_id != 0) {
    if (Result<DrmEncoderInfo> current = device_->encoder(connector_.encoder_id);
        current && current->crtc_id != 0) {
      for (size_t i = 0; i < crtcs.size(); ++i) {
        if (crtcs[i] == current->crtc_id) {
          crtc_id_ = crtcs[i];
          crtc_index_ = i;
          saved_connectors_ = {connector_.id};
          return Ok{};
        }
      }
    }
  }
  // Else a free one that an encoder of the connector can use: not lit, and
  // driving no other connector (taking it would blank another screen).
  std::vector<uint32_t> taken;
  for (uint32_t id : res->connectors) {
    if (id == connector_.id) {
      continue;
    }
    if (Result<DrmConnectorInfo> other = device_->connector(id, false);
        other && other->encoder_id != 0) {
      if (Result<DrmEncoderInfo> e = device_->encoder(other->encoder_id); e && e->crtc_id != 0) {
        taken.push_back(e->crtc_id);
      }
    }
  }
  for (uint32_t id : crtcs) {
    if (Result<DrmCrtcInfo> c = device_->crtc(id); c && c->mode) {
      taken.push_back(id);
    }
  }
  bool possible = false;
  for (uint32_t encoder_id : connector_.encoder_ids) {
    Result<DrmEncoderInfo> encoder = device_->encoder(encoder_id);
    if (!encoder) {
      continue;
    }
    for (size_t i = 0; i < crtcs.size() && i < 32; ++i) {
      if ((encoder->possible_crtcs & (1u << i)) == 0) {
        continue;
      }
      possible = true;
      if (std::find(taken.begin(), taken.end(), crtcs[i]) == taken.end()) {
        crtc_id_ = crtcs[i];
        crtc_index_ = i;
        saved_connectors_.clear();  // it drove nothing
        return Ok{};
      }
    }
  }
  return Error::device(where() + (possible
                                      ? ": no free CRTC (each one this connector can use drives "
                                        "another connector)"
                                      : ": no CRTC can drive this connector"));
}

Status KmsDisplay::prepareAtomic() {
  Result<std::vector<uint32_t>> planes = device_->planes();
  if (!planes) {
    return planes.error();
  }
  // The primary plane that is on the CRTC now (the console's), else the
  // first primary plane that can drive it; both must take XRGB8888. Other
  // planes left on the CRTC by a previous DRM master are switched off by
  // the modeset.
  leftover_planes_.clear();
  std::optional<std::vector<DrmProperty>> chosen_props;
  bool chosen_on_crtc = false;
  for (uint32_t id : *planes) {
    Result<DrmPlaneInfo> plane = device_->plane(id);
    if (!plane || (plane->possible_crtcs & (1u << crtc_index_)) == 0) {
      continue;
    }
    Result<std::vector<DrmProperty>> props = device_->properties(id, DrmObjectType::Plane);
    if (!props) {
      continue;
    }
    const bool on_crtc = plane->crtc_id == crtc_id_ && plane->fb_id != 0;
    if (on_crtc) {
      const std::optional<uint32_t> fb = propertyId(*props, "FB_ID");
      const std::optional<uint32_t> crtc = propertyId(*props, "CRTC_ID");
      if (fb && crtc) {
        leftover_planes_.push_back({id, *fb, *crtc});
      }
    }
    bool xrgb = false;
    for (uint32_t f : plane->formats) {
      xrgb = xrgb || f == kFourccXrgb8888;
    }
    bool primary = false;
    for (const DrmProperty& p : *props) {
      primary = primary || (p.name == "type" && p.value == kPlaneTypePrimary);
    }
    if (!xrgb || !primary || (chosen_props && (chosen_on_crtc || !on_crtc))) {
      continue;
    }
    plane_id_ = id;
    chosen_props = std::move(*props);
    chosen_on_crtc = on_crtc;
  }
  leftover_planes_.erase(
      std::remove_if(leftover_planes_.begin(), leftover_planes_.end(),
                     [this](const LeftoverPlane& p) { return p.id == plane_id_; }),
      leftover_planes_.end());
  for (const LeftoverPlane& p : leftover_planes_) {
    kmsInfo(where() + ": plane " + std::to_string(p.id) +
            " was left on by a previous DRM master; switching it off");
  }
  if (chosen_props) {
    const uint32_t id = plane_id_;
    const std::vector<DrmProperty>* props = &*chosen_props;
    const struct {
      const char* name;
      uint32_t* id;
    } wanted[] = {{"FB_ID", &ids_.plane_fb_id},   {"CRTC_ID", &ids_.plane_crtc_id},
                  {"SRC_X", &ids_.plane_src_x},   {"SRC_Y", &ids_.plane_src_y},
                  {"SRC_W", &ids_.plane_src_w},   {"SRC_H", &ids_.plane_src_h},
                  {"CRTC_X", &ids_.plane_crtc_x}, {"CRTC_Y", &ids_.plane_crtc_y},
                  {"CRTC_W", &ids_.plane_crtc_w}, {"CRTC_H", &ids_.plane_crtc_h}};
    for (const auto& w : wanted) {
      const std::optional<uint32_t> pid = propertyId(*props, w.name);
      if (!pid) {
        return Error::device("plane " + std::to_string(id) + " has no " + w.name + " property");
      }
      *w.id = *pid;
    }
  }
  if (plane_id_ == 0) {
    return Error::device("no primary plane for CRTC " + std::to_string(crtc_id_) +
                         " takes XRGB8888");
  }
  Result<std::vector<DrmProperty>> conn =
      device_->properties(connector_.id, DrmObjectType::Connector);
  Result<std::vector<DrmProperty>> crtc = device_->properties(crtc_id_, DrmObjectType::Crtc);
  if (!conn) {
    return conn.error();
  }
  if (!crtc) {
    return crtc.error();
  }
  const std::optional<uint32_t> conn_crtc = propertyId(*conn, "CRTC_ID");
  const std::optional<uint32_t> mode_id = propertyId(*crtc, "MODE_ID");
  const std::optional<uint32_t> active = propertyId(*crtc, "ACTIVE");
  if (!conn_crtc || !mode_id || !active) {
    return Error::device("the connector or CRTC lacks CRTC_ID / MODE_ID / ACTIVE");
  }
  ids_.connector_crtc_id = *conn_crtc;
  ids_.crtc_mode_id = *mode_id;
  ids_.crtc_active = *active;
  return Ok{};
}

Status KmsDisplay::makeBuffers(uint32_t width, uint32_t height) {
  if (buffers_.size() == kBufferCount && buffers_[0].dumb.width == width &&
      buffers_[0].dumb.height == height) {
    return Ok{};
  }
  freeBuffers();
  for (size_t i = 0; i < kBufferCount; ++i) {
    Result<DumbBuffer> dumb = device_->createDumbBuffer(width, height, 32);
    if (!dumb) {
      freeBuffers();
      return dumb.error();
    }
    buffers_.push_back(Buffer{*dumb, nullptr, 0});
    Result<uint8_t*> map = device_->mapDumbBuffer(*dumb);
    if (!map) {
      freeBuffers();
      return map.error();
    }
    buffers_.back().map = *map;
    Result<uint32_t> fb = device_->addFramebuffer(*dumb, kFourccXrgb8888);
    if (!fb) {
      freeBuffers();
      return fb.error();
    }
    buffers_.back().fb_id = *fb;
  }
  staging_.create(static_cast<int>(height), static_cast<int>(width), CV_8UC4);
  return Ok{};
}

void KmsDisplay::freeBuffers() {
  for (Buffer& b : buffers_) {
    if (b.fb_id != 0) {
      static_cast<void>(device_->removeFramebuffer(b.fb_id));
    }
    if (b.map != nullptr) {
      device_->unmapDumbBuffer(b.map, b.dumb.size);
    }
    static_cast<void>(device_->destroyDumbBuffer(b.dumb.handle));
  }
  buffers_.clear();
}

std::vector<AtomicProperty> KmsDisplay::modesetRequest(uint32_t blob_id, uint32_t fb_id,
                                                       uint32_t width, uint32_t height) const {
  const uint32_t crtc = fb_id != 0 ? crtc_id_ : 0;
  std::vector<AtomicProperty> request = {
      {connector_.id, ids_.connector_crtc_id, crtc},
      {crtc_id_, ids_.crtc_mode_id, blob_id},
      {crtc_id_, ids_.crtc_active, blob_id != 0 ? 1u : 0u},
      {plane_id_, ids_.plane_fb_id, fb_id},
      {plane_id_, ids_.plane_crtc_id, crtc},
      {plane_id_, ids_.plane_src_x, 0},
      {plane_id_, ids_.plane_src_y, 0},
      {plane_id_, ids_.plane_src_w, uint64_t{width} << 16},  // 16.16 fixed point
      {plane_id_, ids_.plane_src_h, uint64_t{height} << 16},
      {plane_id_, ids_.plane_crtc_x, 0},
      {plane_id_, ids_.plane_crtc_y, 0},
      {plane_id_, ids_.plane_crtc_w, width},
      {plane_id_, ids_.plane_crtc_h, height},
  };
  // After the 13 above (switchCrtcOff() keeps the first 5).
  for (const LeftoverPlane& p : leftover_planes_) {
    request.push_back({p.id, p.fb_id_prop, 0});
    request.push_back({p.id, p.crtc_id_prop, 0});
  }
  return request;
}

const DrmModeInfo* KmsDisplay::findMode(const DisplayMode& mode) const {
  const DrmModeInfo* found = nullptr;
  for (const DrmModeInfo& m : connector_.modes) {
    if (!m.interlaced() && m.hdisplay == mode.width && m.vdisplay == mode.height &&
        std::fabs(m.refreshHz() - mode.refresh_hz) < 0.01 &&
        (found == nullptr || (m.preferred() && !found->preferred()))) {
      found = &m;
    }
  }
  return found;
}

void KmsDisplay::waitForFlip(int timeout_ms) {
  if (!in_flight_) {
    return;
  }
  pollfd pfd{device_->fd(), POLLIN, 0};
  if (::poll(&pfd, 1, timeout_ms) > 0) {
    if (Result<std::vector<PageFlipEvent>> events = device_->readEvents(); events) {
      for (const PageFlipEvent& e : *events) {
        if (e.user_data == in_flight_->sequence) {
          front_ = in_flight_->buffer;
          in_flight_.reset();
          return;
        }
      }
    }
  }
  giveUpFlip();
}

void KmsDisplay::giveUpFlip() {
  given_up_ = in_flight_;
  in_flight_.reset();
}

void KmsDisplay::noteEvent(const PageFlipEvent& event) {
  if (given_up_ && event.user_data == given_up_->sequence) {
    front_ = given_up_->buffer;  // it did reach the screen
    given_up_.reset();
  }
}

int64_t KmsDisplay::nowNs() const {
  if (options_.now_ns) {
    return options_.now_ns();
  }
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int KmsDisplay::discardEventsDevice() {
  Result<std::vector<PageFlipEvent>> events = device_->readEvents();
  if (!events) {
    kmsWarning(events.error().message);
    return 0;
  }
  for (const PageFlipEvent& e : *events) {
    noteEvent(e);
  }
  return static_cast<int>(events->size());
}

bool KmsDisplay::flipTimedOutDevice() {
  if (!in_flight_ ||
      nowNs() - in_flight_->committed_ns < int64_t{options_.flip_timeout_ms} * 1'000'000) {
    return false;
  }
  kmsWarning(where() + ": no flip event for frame " + std::to_string(in_flight_->sequence) +
             " after " + std::to_string(options_.flip_timeout_ms) + " ms; giving it up");
  giveUpFlip();
  return true;
}

Status KmsDisplay::setModeDevice(const DisplayMode& mode) {
  waitForFlip(kFlipWaitMs);
  if (Status status = ensureMaster(); !status) {
    return status;
  }
  const DrmModeInfo* info = findMode(mode);
  if (info == nullptr) {
    return Error::device(where() + ": no mode " + mode.name + "; offered: " + modeList(modes()));
  }
  const DrmModeInfo timing = *info;
  if (Status status = makeBuffers(timing.hdisplay, timing.vdisplay); !status) {
    return Error::device(where() + ": " + status.error().message);
  }
  std::memset(buffers_[0].map, 0, buffers_[0].dumb.size);  // black; a write, never a read
  front_ = 0;
  modeset_tried_ = true;
  if (atomic_) {
    Result<uint32_t> blob = device_->createModeBlob(timing);
    if (!blob) {
      return Error::device(where() + ": " + blob.error().message);
    }
    const std::vector<AtomicProperty> request =
        modesetRequest(*blob, buffers_[0].fb_id, timing.hdisplay, timing.vdisplay);
    AtomicFlags test;
    test.test_only = true;
    test.allow_modeset = true;
    if (Status tested = device_->atomicCommit(request, test, 0); !tested) {
      static_cast<void>(device_->destroyBlob(*blob));
      kmsWarning(where() + ": atomic test commit of " + mode.name + " refused (" +
                 tested.error().message + "); falling back to legacy modesetting");
      atomic_ = false;
    } else {
      AtomicFlags modeset;
      modeset.allow_modeset = true;  // blocking, and no flip event to wait for
      if (Status done = device_->atomicCommit(request, modeset, 0); !done) {
        static_cast<void>(device_->destroyBlob(*blob));
        return Error::device(where() + ": modeset to " + mode.name +
                             " failed: " + done.error().message);
      }
      if (mode_blob_ != 0) {
        static_cast<void>(device_->destroyBlob(mode_blob_));
      }
      mode_blob_ = *blob;
    }
  }
  if (!atomic_) {
    if (Status done = device_->setCrtc(crtc_id_, buffers_[0].fb_id, 0, 0, {connector_.id}, timing);
        !done) {
      return Error::device(where() + ": modeset to " + mode.name +
                           " failed: " + done.error().message);
    }
  }
  link_lost_ = false;
  crtc_off_ = false;
  kmsInfo(where() + ": mode " + mode.name + " set (" + (atomic_ ? "atomic" : "legacy") + ")");
  return Ok{};
}

Status KmsDisplay::commitDevice(const cv::Mat& panel_bgr, uint64_t sequence) {
  if (link_lost_) {
    return Error::device(where() + ": panel disconnected; frame " + std::to_string(sequence) +
                         " not shown");
  }
  // Neither the buffer on screen nor one a given-up flip may still put there.
  size_t next = (front_ + 1) % buffers_.size();
  if (given_up_ && next == given_up_->buffer) {
    next = (next + 1) % buffers_.size();
  }
  Buffer& target = buffers_[next];
  // Convert in cached memory, then stream whole rows into the map (its own pitch).
  cv::cvtColor(panel_bgr, staging_, cv::COLOR_BGR2BGRA);
  const size_t row_bytes = static_cast<size_t>(staging_.cols) * 4;
  for (int y = 0; y < staging_.rows; ++y) {
    std::memcpy(target.map + static_cast<size_t>(y) * target.dumb.pitch, staging_.ptr(y),
                row_bytes);
  }
  Status status = Ok{};
  if (atomic_) {
    AtomicFlags flip;
    flip.nonblock = true;
    flip.page_flip_event = true;
    status = device_->atomicCommit({{plane_id_, ids_.plane_fb_id, target.fb_id}}, flip, sequence);
  } else {
    status = device_->pageFlip(crtc_id_, target.fb_id, sequence);
  }
  if (!status) {
    return Error::device(where() + ": flip to frame " + std::to_string(sequence) +
                         " failed: " + status.error().message);
  }
  in_flight_ = InFlight{sequence, next, nowNs()};
  return Ok{};
}

std::optional<int64_t> KmsDisplay::takeCompletedFlipDevice() {
  Result<std::vector<PageFlipEvent>> events = device_->readEvents();
  if (!events) {
    kmsWarning(events.error().message);
    return std::nullopt;
  }
  std::optional<int64_t> done;
  for (const PageFlipEvent& e : *events) {
    // Anything else is the event of a flip we stopped waiting for.
    if (in_flight_ && e.user_data == in_flight_->sequence) {
      done = e.timestamp_ns;
    } else {
      noteEvent(e);
    }
  }
  if (!done) {
    return std::nullopt;
  }
  front_ = in_flight_->buffer;
  in_flight_.reset();
  given_up_.reset();  // a later flip is on screen now
  if (link_lost_ && !crtc_off_) {
    switchCrtcOff();
  }
  return done;
}

void KmsDisplay::switchCrtcOff() {
  crtc_off_ = true;  // once per unplug, even if it fails
  Status status = Ok{};
  if (atomic_) {
    AtomicFlags off;
    off.allow_modeset = true;
    std::vector<AtomicProperty> request = modesetRequest(0, 0, 0, 0);
    request.resize(5);  // the connector, the CRTC and the plane's FB_ID / CRTC_ID
    status = device_->atomicCommit(request, off, 0);
  } else {
    status = device_->setCrtc(crtc_id_, 0, 0, 0, {}, std::nullopt);
  }
  if (!status) {
    kmsWarning(where() + ": cannot switch the CRTC off: " + status.error().message + ", ignoring");
  }
}

std::optional<DisplayMode> KmsDisplay::modeToRestore() const {
  const std::vector<DisplayMode> offered = modes();
  if (const std::optional<DisplayMode>& current = currentMode()) {
    if (const DisplayMode* same =
            pickMode(offered, {current->width, current->height, current->refresh_hz})) {
      return *same;
    }
  }
  if (const std::optional<ModeRequest> request = parseModeRequest(options_.mode)) {
    if (const DisplayMode* configured = pickMode(offered, *request)) {
      return *configured;
    }
  }
  if (const DisplayMode* preferred = preferredMode(offered)) {
    return *preferred;
  }
  return std::nullopt;
}

DisplayLink KmsDisplay::checkLink() {
  Result<DrmConnectorInfo> now = device_->connector(connector_.id, false);
  if (!now || now->status == ConnectorStatus::Disconnected) {
    if (!link_lost_) {
      link_lost_ = true;
      kmsWarning(where() + ": panel disconnected" +
                 (now ? std::string() : " (" + now.error().message + ")"));
    }
    if (!in_flight_ && !crtc_off_) {
      switchCrtcOff();
    }
    return DisplayLink::Disconnected;
  }
  if (!link_lost_) {
    return DisplayLink::Connected;
  }
  // Back: the panel (or another one) may offer other modes now.
  Result<DrmConnectorInfo> probed = device_->connector(connector_.id, true);
  if (!probed) {
    return DisplayLink::Disconnected;
  }
  connector_ = std::move(*probed);
  const std::optional<DisplayMode> target = modeToRestore();
  if (!target) {
    return DisplayLink::Disconnected;
  }
  // The base class's setMode() also forgets a flip it still waits for; when
  // there is none and the mode stays, a failed modeset keeps currentMode().
  const std::optional<DisplayMode>& current = currentMode();
  const bool same_mode = current && current->name == target->name;
  Status status = same_mode && !flipPending() ? setModeDevice(*target) : setMode(*target);
  if (!status) {
    kmsWarning(where() + ": panel back but " + status.error().message);
    return DisplayLink::Disconnected;
  }
  kmsInfo(where() + ": panel back, mode " + target->name + " set again");
  return DisplayLink::Restored;
}

KmsDisplay::~KmsDisplay() {
  waitForFlip(kFlipWaitMs);
  if (saved_crtc_ && modeset_tried_) {
    const DrmCrtcInfo& s = *saved_crtc_;
    // Exactly what was there: the console on the connectors it drove, or
    // off (a CRTC that was free).
    Status status = s.mode && !saved_connectors_.empty()
                        ? device_->setCrtc(s.id, s.fb_id, s.x, s.y, saved_connectors_, s.mode)
                        : device_->setCrtc(s.id, 0, 0, 0, {}, std::nullopt);
    if (!status) {
      kmsWarning(where() + ": cannot restore the console's CRTC: " + status.error().message);
    }
  }
  freeBuffers();
  if (mode_blob_ != 0) {
    static_cast<void>(device_->destroyBlob(mode_blob_));
  }
  if (device_->isMaster()) {
    static_cast<void>(device_->dropMaster());
  }
}

std::vector<DisplayMode> KmsDisplay::modes() const {
  return displayModes(connector_);
}

Result<std::unique_ptr<Display>> KmsDisplay::create(const BackendContext& ctx,
                                                    const DrmCards& cards) {
  SettingsReader reader(ctx);
  KmsOptions options;
  reader.text("card", options.card);
  reader.text("connector", options.connector);
  reader.text("mode", options.mode);
  reader.boolean("force_legacy", options.force_legacy);
  reader.integer("flip_timeout_ms", 10, 60'000, options.flip_timeout_ms);
  if (!reader.failed() && !options.mode.empty() && !parseModeRequest(options.mode)) {
    reader.fail("mode",
                "must read WxH or WxH@R, e.g. \"3840x2160@60\", not \"" + options.mode + "\"");
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  Result<std::unique_ptr<KmsDisplay>> display = open(std::move(options), cards);
  if (!display) {
    return display.error();
  }
  return std::unique_ptr<Display>(std::move(*display));
}

}  // namespace lenslet::hal::kms

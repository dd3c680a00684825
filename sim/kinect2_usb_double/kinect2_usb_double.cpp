#include "sim/kinect2_usb_double/kinect2_usb_double.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <functional>
#include <map>
#include <utility>

#include "hal/kinect2/command_protocol.h"
#include "hal/kinect2/depth_stream_parser.h"
#include "hal/kinect2/kinect2_device.h"
#include "sim/kinect2_usb_double/host_call_script.h"
#include "sim/kinect2_usb_double/stream_pump.h"

namespace lenslet::sim::kinect2_usb_double {

namespace k2 = hal::kinect2;
using hal::kinect2::TransferStatus;

namespace {

std::string hexText(unsigned value, int digits) {
  char text[16];
  std::snprintf(text, sizeof text, "%0*x", digits, value);
  return text;
}

}  // namespace

struct Kinect2UsbDouble::State {
  explicit State(Kinect2Content c) : content(std::move(c)) {}

  const Kinect2Content content;
  mutable std::mutex mutex;
  std::condition_variable wake;

  bool present = true;
  uint64_t generation = 0;  // bumped by unplug: old handles stay dead
  int opens = 0;
  std::vector<std::string> violations;
  std::vector<std::string> operations;
  std::vector<std::pair<Kinect2Fault, bool>> faults;  // fault, used
  uint32_t frames_sent = 0;
  std::function<void(uint32_t)> frame_observer;

  // Session (reset by open()).
  HostCallScript script;
  uint32_t expected_sequence = 0;
  std::deque<std::vector<uint8_t>> responses;
  int status_polls = 0;
  bool streaming_on = false;
  int depth_alt = 0;
  std::map<uint8_t, StreamPool> pools;
  std::function<void(const std::string&)> disconnect_handler;

  std::thread thread;
  uint64_t thread_generation = 0;
  bool stop_thread = false;

  std::string name() const {
    k2::UsbDeviceInfo info;
    info.vendor_id = k2::kMicrosoftVendorId;
    info.product_id = content.product_id;
    info.serial = content.serial;
    return k2::deviceName(info);
  }

  void violate(const std::string& what) { violations.push_back(what); }

  // Under mutex.
  void check(const std::string& op) {
    operations.push_back(op);
    if (std::optional<std::string> violation = script.check(op)) {
      violate(*violation);
    }
  }

  bool faultHits(Kinect2FaultKind kind, uint32_t frame, int packet, uint32_t command_id) {
    for (auto& [fault, used] : faults) {
      if (fault.kind != kind) {
        continue;
      }
      const bool stream = kind == Kinect2FaultKind::DropIsoPacket ||
                          kind == Kinect2FaultKind::FailDepthTransfers ||
                          kind == Kinect2FaultKind::CorruptColorFooter ||
                          kind == Kinect2FaultKind::ShortColorTransfer;
      if (stream && fault.frame == frame && fault.packet == packet) {
        return true;
      }
      if (kind == Kinect2FaultKind::CommandTimeoutAlways && fault.command_id == command_id) {
        return true;
      }
      if (kind == Kinect2FaultKind::CommandTimeoutOnce && fault.command_id == command_id && !used) {
        used = true;
        return true;
      }
    }
    return false;
  }

  std::vector<uint8_t> responseFor(const k2::Request& r) {
    using namespace k2::command_id;
    switch (r.id) {
      case kReadFirmwareVersions:
        return k2::encodeFirmwareVersions(content.firmware);
      case kReadHardwareInfo:
        return content.hardware_info;
      case kReadDataPage: {
        const uint32_t page = r.params.empty() ? 0 : r.params[0];
        if (page == k2::data_page::kSerial) {
          return k2::encodeSerial(content.serial);
        }
        if (page == k2::data_page::kP0Tables) {
          return content.p0_tables;
        }
        if (page == k2::data_page::kDepthParams) {
          return content.depth_params;
        }
        if (page == k2::data_page::kColorParams) {
          return content.color_params;
        }
        return {};
      }
      case kReadStatus: {
        ++status_polls;
        const uint32_t status = status_polls >= content.status_polls_until_ready
                                    ? content.ready_status
                                    : (content.ready_status & ~1u);
        std::vector<uint8_t> bytes(4);
        std::memcpy(bytes.data(), &status, 4);
        return bytes;
      }
      default:
        return {};
    }
  }

  void command(std::span<const uint8_t> bytes) {
    Result<k2::Request> parsed = k2::parseRequest(bytes);
    if (!parsed) {
      operations.push_back("cmd ?");
      violate(parsed.error().message);
      return;
    }
    const k2::Request& r = *parsed;
    std::string op = "cmd " + hexText(r.id, 2);
    for (const uint32_t p : r.params) {
      op += ' ';
      op += std::to_string(p);
    }
    if (faultHits(Kinect2FaultKind::CommandTimeoutOnce, 0, 0, r.id) ||
        faultHits(Kinect2FaultKind::CommandTimeoutAlways, 0, 0, r.id)) {
      operations.push_back(op + " (no answer)");
      return;  // neither the script nor the sequence moves: the host should send it again
    }
    check(op);
    if (r.magic != k2::kRequestMagic) {
      violate(op + ": magic 0x" + hexText(r.magic, 8));
    }
    if (r.reserved != 0) {
      violate(op + ": reserved word " + std::to_string(r.reserved));
    }
    if (r.sequence != expected_sequence) {
      violate(op + ": sequence " + std::to_string(r.sequence) + ", expected " +
              std::to_string(expected_sequence));
    }
    expected_sequence = r.sequence + 1;
    const std::optional<uint32_t> max = expectedMaxResponse(r.id, r.params);
    if (!max) {
      violate(op + ": unknown command");
    } else if (*max != r.max_response_bytes) {
      violate(op + ": max_response_length " + std::to_string(r.max_response_bytes) + ", expected " +
              std::to_string(*max));
    }
    if (r.params.size() != expectedParams(r.id)) {
      violate(op + ": " + std::to_string(r.params.size()) + " parameters");
    }
    if (r.id == k2::command_id::kSetStreaming && !r.params.empty()) {
      streaming_on = r.params[0] == 1;
    }
    if (r.max_response_bytes > 0) {
      std::vector<uint8_t> data = responseFor(r);
      if (data.size() > r.max_response_bytes) {
        violate(op + ": response of " + std::to_string(data.size()) +
                " bytes does not fit max_response_length");
        data.resize(r.max_response_bytes);
      }
      responses.push_back(std::move(data));
    }
    responses.push_back(k2::encodeCompletion(r.sequence));
  }
};

namespace {

using StatePtr = std::shared_ptr<Kinect2UsbDouble::State>;

void streamLoop(const StatePtr& s) {
  const Kinect2Content& c = s->content;
  const auto period = std::chrono::duration<double, std::milli>(c.frame_period_ms);
  auto next = std::chrono::steady_clock::now();
  for (;;) {
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::optional<StreamPool> color, depth;
    uint32_t frame = 0;
    FrameFaults faults;
    {
      std::unique_lock lock(s->mutex);
      s->wake.wait_until(lock, next, [&] { return s->stop_thread || !s->present; });
      if (s->stop_thread) {
        return;
      }
      if (!s->present) {
        // Every pool completes with NoDevice, then the handler runs.
        std::map<uint8_t, StreamPool> pools = std::move(s->pools);
        s->pools.clear();
        auto handler = s->disconnect_handler;
        s->disconnect_handler = nullptr;
        lock.unlock();
        for (auto& [endpoint, pool] : pools) {
          k2::CompletedTransfer t;
          t.endpoint = endpoint;
          t.status = TransferStatus::NoDevice;
          pool.callback(t);
        }
        if (handler) {
          handler(s->name() + ": device unplugged");
        }
        return;
      }
      if (auto it = s->pools.find(k2::kColorEndpoint); it != s->pools.end()) {
        color = it->second;
      }
      if (auto it = s->pools.find(k2::kDepthEndpoint); it != s->pools.end()) {
        depth = it->second;
      }
      frame = s->frames_sent;
      faults.corrupt_color_footer = s->faultHits(Kinect2FaultKind::CorruptColorFooter, frame, 0, 0);
      faults.short_color_transfer = s->faultHits(Kinect2FaultKind::ShortColorTransfer, frame, 0, 0);
      faults.fail_depth_transfers = s->faultHits(Kinect2FaultKind::FailDepthTransfers, frame, 0, 0);
      for (int p = 0; p < static_cast<int>(k2::kSubImagesInFrame) * k2::kDepthPacketsPerSubImage;
           ++p) {
        if (s->faultHits(Kinect2FaultKind::DropIsoPacket, frame, p, 0)) {
          faults.dropped_iso_packets.push_back(p);
        }
      }
    }
    const StreamContent content{c.jpeg, c.raw_depth, c.zero_packets_between};
    pumpFrame(frame, content, faults, color ? &*color : nullptr, depth ? &*depth : nullptr);
    std::function<void(uint32_t)> observer;
    {
      const std::lock_guard lock(s->mutex);
      ++s->frames_sent;
      observer = s->frame_observer;
    }
    if (observer) {
      observer(frame);
    }
  }
}

class SimulatedUsbDevice final : public k2::UsbDevice {
 public:
  SimulatedUsbDevice(StatePtr state, uint64_t generation)
      : s_(std::move(state)), generation_(generation), name_(s_->name()) {
    info_.vendor_id = k2::kMicrosoftVendorId;
    info_.product_id = s_->content.product_id;
    info_.bus = s_->content.bus;
    info_.address = s_->content.address;
    info_.serial = s_->content.serial;
  }
  ~SimulatedUsbDevice() override { stopStreams(); }

  const std::string& name() const override { return name_; }
  const k2::UsbDeviceInfo& info() const override { return info_; }

  Result<int> configuration() override {
    if (Status s = op("get_configuration", "get configuration", [] {}); !s) {
      return s.error();
    }
    return 1;
  }
  Status setConfiguration(int value) override {
    return op("set_configuration " + std::to_string(value), "set configuration", [&] {
      s_->violate("set_configuration(" + std::to_string(value) +
                  ") while the configuration is already 1 (BUSY while audio is bound)");
    });
  }
  Status claimInterface(int interface) override {
    return op("claim " + std::to_string(interface), "claim interface", [] {});
  }
  Status releaseInterface(int interface) override {
    return op("release " + std::to_string(interface), "release interface", [] {});
  }
  Status setAltSetting(int interface, int alt) override {
    return op("alt " + std::to_string(interface) + " " + std::to_string(alt), "set alt setting",
              [&] {
                if (interface == k2::kDepthInterface) {
                  if (alt == 0 && s_->pools.count(k2::kDepthEndpoint) != 0) {
                    s_->violate("alt 1 0 while depth transfers are in flight");
                  }
                  s_->depth_alt = alt;
                }
              });
  }
  Status control(const k2::ControlRequest& r, std::span<const uint8_t> data,
                 unsigned /*timeout_ms*/) override {
    const std::string token = "control " + hexText(r.request_type, 2) + " " +
                              hexText(r.request, 2) + " " + hexText(r.value, 4) + " " +
                              hexText(r.index, 4);
    if (r.request == k2::usb_request::kSetSel && r.request_type == 0) {
      // Real devices answer SET_SEL with an overflow; it is not part of the script.
      std::lock_guard lock(s_->mutex);
      if (!alive()) {
        return gone("control SET_SEL");
      }
      s_->operations.push_back(token);
      (void)data;
      return k2::transferError(name_, "control SET_SEL", TransferStatus::Overflow);
    }
    return op(token, "control " + hexText(r.request, 2), [] {});
  }
  Result<size_t> bulkWrite(uint8_t endpoint, std::span<const uint8_t> data,
                           unsigned /*timeout_ms*/) override {
    const std::string call = "bulk OUT 0x" + hexText(endpoint, 2);
    std::lock_guard lock(s_->mutex);
    if (!alive()) {
      return gone(call);
    }
    if (endpoint != k2::kCommandOutEndpoint) {
      s_->violate(call + ": not the command endpoint");
      return data.size();
    }
    s_->command(data);
    return data.size();
  }
  Result<size_t> bulkRead(uint8_t endpoint, std::span<uint8_t> buffer,
                          unsigned /*timeout_ms*/) override {
    const std::string call = "bulk IN 0x" + hexText(endpoint, 2);
    std::lock_guard lock(s_->mutex);
    if (!alive()) {
      return gone(call);
    }
    if (endpoint != k2::kCommandInEndpoint || s_->responses.empty()) {
      return k2::transferError(name_, call, TransferStatus::TimedOut);
    }
    std::vector<uint8_t> front = std::move(s_->responses.front());
    s_->responses.pop_front();
    if (front.size() > buffer.size()) {
      return k2::transferError(name_, call, TransferStatus::Overflow);
    }
    std::copy(front.begin(), front.end(), buffer.begin());
    return front.size();
  }
  Result<uint32_t> isoBytesPerInterval(int interface, int alt, uint8_t endpoint) override {
    const std::string token = "iso_bpi " + std::to_string(interface) + " " + std::to_string(alt) +
                              " " + hexText(endpoint, 2);
    if (Status s = op(token, "SuperSpeed endpoint companion", [] {}); !s) {
      return s.error();
    }
    return s_->content.iso_bytes_per_interval;
  }
  Status startStream(const k2::StreamPoolConfig& config, k2::TransferCallback callback) override {
    const std::string call = "submit 0x" + hexText(config.endpoint, 2);
    std::lock_guard lock(s_->mutex);
    if (!alive()) {
      return gone(call);
    }
    s_->operations.push_back("stream " + hexText(config.endpoint, 2));
    if (!s_->streaming_on) {
      s_->violate(call + " before SET_STREAMING on");
    }
    if (config.endpoint == k2::kDepthEndpoint && s_->depth_alt != 1) {
      s_->violate(call + " while interface 1 is at alt " + std::to_string(s_->depth_alt));
    }
    if (config.isochronous &&
        (config.packets_per_transfer < 1 || config.packets_per_transfer > 128 ||
         config.bytes_per_packet < s_->content.iso_bytes_per_interval)) {
      s_->violate(call + ": iso pool of " + std::to_string(config.packets_per_transfer) + " x " +
                  std::to_string(config.bytes_per_packet) + " bytes");
    }
    s_->pools[config.endpoint] = StreamPool{config, std::move(callback)};
    if (!s_->thread.joinable()) {
      s_->stop_thread = false;
      s_->thread_generation = generation_;
      s_->thread = std::thread([state = s_] { streamLoop(state); });
    }
    return Ok{};
  }
  void stopStreams() override {
    std::thread thread;
    {
      std::lock_guard lock(s_->mutex);
      // A stale handle (after unplug) must not stop the next session's thread.
      if (!s_->thread.joinable() || s_->thread_generation != generation_) {
        return;
      }
      s_->stop_thread = true;
      thread = std::move(s_->thread);
      s_->wake.notify_all();
    }
    if (thread.joinable()) {
      thread.join();
    }
    std::lock_guard lock(s_->mutex);
    if (generation_ == s_->generation) {
      s_->pools.clear();
    }
  }
  void setDisconnectHandler(std::function<void(const std::string&)> handler) override {
    std::lock_guard lock(s_->mutex);
    if (alive()) {
      s_->disconnect_handler = std::move(handler);
    }
  }

 private:
  bool alive() const { return s_->present && s_->generation == generation_; }
  Error gone(const std::string& call) const {
    return k2::transferError(name_, call, TransferStatus::NoDevice);
  }
  template <typename F>
  Status op(const std::string& token, const std::string& call, F&& also) {
    std::lock_guard lock(s_->mutex);
    if (!alive()) {
      return gone(call);
    }
    s_->check(token);
    also();
    return Ok{};
  }

  StatePtr s_;
  uint64_t generation_;
  std::string name_;
  k2::UsbDeviceInfo info_;
};

}  // namespace

Kinect2UsbDouble::Kinect2UsbDouble(Kinect2Content content)
    : state_(std::make_shared<State>(std::move(content))) {}

Kinect2UsbDouble::~Kinect2UsbDouble() {
  std::thread thread;
  {
    std::lock_guard lock(state_->mutex);
    state_->stop_thread = true;
    thread = std::move(state_->thread);
    state_->wake.notify_all();
  }
  if (thread.joinable()) {
    thread.join();
  }
}

std::vector<hal::kinect2::UsbDeviceInfo> Kinect2UsbDouble::enumerate() {
  std::lock_guard lock(state_->mutex);
  if (!state_->present) {
    return {};
  }
  k2::UsbDeviceInfo info;
  info.vendor_id = k2::kMicrosoftVendorId;
  info.product_id = state_->content.product_id;
  info.bus = state_->content.bus;
  info.address = state_->content.address;
  info.serial = state_->content.serial;
  return {info};
}

Result<std::unique_ptr<hal::kinect2::UsbDevice>> Kinect2UsbDouble::open(const std::string& serial) {
  std::lock_guard lock(state_->mutex);
  if (!state_->present || (!serial.empty() && serial != state_->content.serial)) {
    return Error::device("no Kinect v2" +
                         (serial.empty() ? std::string() : " with serial " + serial) + " attached");
  }
  State& s = *state_;
  ++s.opens;
  s.script.restart();
  s.expected_sequence = 0;
  s.responses.clear();
  s.status_polls = 0;
  s.streaming_on = false;
  s.depth_alt = 0;
  s.pools.clear();
  s.disconnect_handler = nullptr;
  return std::unique_ptr<hal::kinect2::UsbDevice>(
      std::make_unique<SimulatedUsbDevice>(state_, s.generation));
}

void Kinect2UsbDouble::inject(const Kinect2Fault& fault) {
  std::lock_guard lock(state_->mutex);
  state_->faults.emplace_back(fault, false);
}

void Kinect2UsbDouble::unplug() {
  std::function<void(const std::string&)> handler;
  {
    std::lock_guard lock(state_->mutex);
    if (!state_->present) {
      return;
    }
    state_->present = false;
    ++state_->generation;
    state_->wake.notify_all();
    if (!state_->thread.joinable()) {
      handler = std::move(state_->disconnect_handler);
      state_->disconnect_handler = nullptr;
    }
  }
  if (handler) {
    handler(state_->name() + ": device unplugged");
  }
}

void Kinect2UsbDouble::replug() {
  std::thread thread;
  {
    std::lock_guard lock(state_->mutex);
    // The old session's stream thread has ended (it saw the unplug); reap it.
    thread = std::move(state_->thread);
  }
  if (thread.joinable()) {
    thread.join();
  }
  std::lock_guard lock(state_->mutex);
  state_->present = true;
  state_->stop_thread = false;
}

std::vector<std::string> Kinect2UsbDouble::violations() const {
  std::lock_guard lock(state_->mutex);
  return state_->violations;
}

std::vector<std::string> Kinect2UsbDouble::operations() const {
  std::lock_guard lock(state_->mutex);
  return state_->operations;
}

void Kinect2UsbDouble::setFrameObserver(std::function<void(uint32_t frame)> observer) {
  const std::lock_guard lock(state_->mutex);
  state_->frame_observer = std::move(observer);
}

uint32_t Kinect2UsbDouble::framesSent() const {
  std::lock_guard lock(state_->mutex);
  return state_->frames_sent;
}

int Kinect2UsbDouble::opens() const {
  std::lock_guard lock(state_->mutex);
  return state_->opens;
}

bool Kinect2UsbDouble::streaming() const {
  std::lock_guard lock(state_->mutex);
  return state_->thread.joinable() && !state_->pools.empty();
}

}  // namespace lenslet::sim::kinect2_usb_double

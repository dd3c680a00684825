#include "sim/hal/sim_camera.h"

#include <cmath>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "hal/settings_reader.h"

namespace lenslet::sim {
namespace {

constexpr double kMinFps = 1.0;
constexpr double kMaxFps = 240.0;

void checkFault(const CameraFault& fault) {
  if (fault.at_ns < 0) {
    throw std::invalid_argument("CameraFault: at_ns must not be negative");
  }
  const bool windowed =
      fault.kind == CameraFaultKind::Stall || fault.kind == CameraFaultKind::Disconnect;
  if (windowed && fault.duration_ns <= 0) {
    throw std::invalid_argument("CameraFault: stall and disconnect need a positive duration");
  }
  if (!windowed && fault.count <= 0) {
    throw std::invalid_argument("CameraFault: repeat and drop need a positive count");
  }
}

void readFault(hal::SettingsReader& r, std::vector<CameraFault>& out) {
  std::string kind;
  int64_t at_ms = -1;
  int64_t duration_ms = -1;
  int count = 1;
  if (!r.has("kind")) {
    return r.failTable("needs kind = \"stall\", \"repeat\", \"drop\" or \"disconnect\"");
  }
  r.oneOf("kind", {"stall", "repeat", "drop", "disconnect"}, kind);
  if (!r.has("at_ms")) {
    return r.failTable("needs at_ms (milliseconds after start)");
  }
  r.integer("at_ms", int64_t{0}, int64_t{86'400'000}, at_ms);
  const bool windowed = kind == "stall" || kind == "disconnect";
  if (windowed) {
    if (!r.has("duration_ms")) {
      return r.failTable("a " + kind + " needs duration_ms");
    }
    r.integer("duration_ms", int64_t{1}, int64_t{86'400'000}, duration_ms);
    if (r.has("count")) {
      return r.fail("count", "applies to repeat and drop only");
    }
  } else {
    r.integer("count", 1, 1'000'000, count);
    if (r.has("duration_ms")) {
      return r.fail("duration_ms", "applies to stall and disconnect only");
    }
  }
  if (r.failed()) {
    return;
  }
  CameraFault fault;
  fault.kind = kind == "stall"    ? CameraFaultKind::Stall
               : kind == "repeat" ? CameraFaultKind::Repeat
               : kind == "drop"   ? CameraFaultKind::Drop
                                  : CameraFaultKind::Disconnect;
  fault.at_ns = at_ms * hal::kNsPerMs;
  fault.duration_ns = windowed ? duration_ms * hal::kNsPerMs : 0;
  fault.count = count;
  out.push_back(fault);
}

RgbdFrame deepCopy(const RgbdFrame& frame) {
  RgbdFrame copy = frame;
  copy.depth_mm = frame.depth_mm.clone();
  copy.color = frame.color.clone();
  return copy;
}

}  // namespace

SimCamera::SimCamera(hal::Clock& clock, std::unique_ptr<FrameGenerator> generator,
                     SimCameraOptions options)
    : DepthCamera(clock, options.camera), generator_(std::move(generator)), fps_(options.fps) {
  if (!generator_) {
    throw std::invalid_argument("SimCamera: no frame generator");
  }
  if (!(fps_ >= kMinFps && fps_ <= kMaxFps)) {
    throw std::invalid_argument("SimCamera: fps must be in 1 .. 240");
  }
  for (const CameraFault& fault : options.faults) {
    injectFault(fault);
  }
}

SimCamera::~SimCamera() {
  stop();
}

Result<std::unique_ptr<hal::DepthCamera>> SimCamera::create(const hal::BackendContext& ctx) {
  hal::SettingsReader reader(ctx);
  SimCameraOptions options;
  std::string generator = "plane";
  int64_t stall_timeout_ms = options.camera.stall_timeout_ns / hal::kNsPerMs;
  reader.text("generator", generator);
  reader.number("fps", kMinFps, kMaxFps, options.fps);
  reader.integer("stall_timeout_ms", int64_t{1}, int64_t{60'000}, stall_timeout_ms);
  options.camera.stall_timeout_ns = stall_timeout_ms * hal::kNsPerMs;
  reader.tables("faults", [&](hal::SettingsReader& r) { readFault(r, options.faults); });

  // Settings tables of every known generator are accepted; the chosen one is read.
  const toml::table* generator_table = nullptr;
  bool known = false;
  std::string names;
  for (const std::string& name : frameGenerators()) {
    const toml::table* t = reader.table(name);
    names += (names.empty() ? "" : ", ") + name;
    if (name == generator) {
      generator_table = t;
      known = true;
    }
  }
  if (!known) {
    reader.fail("generator", "must be a registered frame generator (" +
                                 (names.empty() ? std::string("none") : names) + ")");
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  const hal::BackendContext generator_ctx{ctx.clock, generator_table, reader.source(),
                                          reader.dotted(generator), ctx.base_dir};
  Result<std::unique_ptr<FrameGenerator>> made = createFrameGenerator(generator, generator_ctx);
  if (!made) {
    return made.error();
  }
  return std::unique_ptr<hal::DepthCamera>(
      std::make_unique<SimCamera>(ctx.clock, std::move(made).value(), std::move(options)));
}

void SimCamera::injectFault(const CameraFault& fault) {
  checkFault(fault);
  const std::lock_guard lock(faults_mutex_);
  faults_.push_back(FaultState{fault, 0});
}

void SimCamera::clearFaults() {
  const std::lock_guard lock(faults_mutex_);
  faults_.clear();
}

int64_t SimCamera::slotOffsetNs(uint64_t k) const {
  return std::llround(static_cast<double>(k + 1) * 1e9 / fps_);
}

Status SimCamera::startDevice() {
  {
    const std::lock_guard lock(faults_mutex_);
    for (FaultState& f : faults_) {
      f.used = 0;
    }
  }
  const int64_t t0 = clock().nowNs();
  // Created here, so that a lockstep clock counts the thread as busy before
  // it runs: no advance can slip past its first wait.
  std::unique_ptr<hal::Clock::Waiter> waiter = clock().createWaiter();
  thread_ = std::jthread([this, t0, w = std::move(waiter)](std::stop_token stop) mutable {
    run(stop, std::move(w), t0);
  });
  return Ok{};
}

void SimCamera::stopDevice() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

bool SimCamera::disconnectedAtLocked(int64_t rel_ns) const {
  for (const FaultState& f : faults_) {
    if (f.fault.kind == CameraFaultKind::Disconnect && rel_ns >= f.fault.at_ns &&
        rel_ns < f.fault.at_ns + f.fault.duration_ns) {
      return true;
    }
  }
  return false;
}

int64_t SimCamera::nextBoundaryLocked(int64_t after_rel_ns, int64_t before_rel_ns) const {
  int64_t next = before_rel_ns;
  for (const FaultState& f : faults_) {
    if (f.fault.kind != CameraFaultKind::Disconnect) {
      continue;
    }
    for (const int64_t b : {f.fault.at_ns, f.fault.at_ns + f.fault.duration_ns}) {
      if (b > after_rel_ns && b < next) {
        next = b;
      }
    }
  }
  return next;
}

SimCamera::SlotAction SimCamera::slotActionLocked(int64_t rel_ns) {
  for (const FaultState& f : faults_) {
    if (f.fault.kind == CameraFaultKind::Stall && rel_ns >= f.fault.at_ns &&
        rel_ns < f.fault.at_ns + f.fault.duration_ns) {
      return SlotAction::Nothing;
    }
  }
  for (const CameraFaultKind kind : {CameraFaultKind::Drop, CameraFaultKind::Repeat}) {
    for (FaultState& f : faults_) {
      if (f.fault.kind == kind && rel_ns >= f.fault.at_ns && f.used < f.fault.count) {
        ++f.used;
        return kind == CameraFaultKind::Drop ? SlotAction::Lose : SlotAction::Resend;
      }
    }
  }
  return SlotAction::Capture;
}

bool SimCamera::repeatPendingLocked() const {
  for (const FaultState& f : faults_) {
    if (f.fault.kind == CameraFaultKind::Repeat && f.used < f.fault.count) {
      return true;
    }
  }
  return false;
}

void SimCamera::run(const std::stop_token& stop, std::unique_ptr<hal::Clock::Waiter> waiter,
                    int64_t t0) {
  uint64_t slot = 0;
  uint64_t sequence = 0;
  bool disconnected = false;
  int64_t last_wake_rel = -1;
  std::optional<RgbdFrame> previous;  // kept (deep) only while a repeat is pending
  try {
    for (;;) {
      const int64_t slot_rel = slotOffsetNs(slot);
      int64_t wake_rel = slot_rel;
      {
        const std::lock_guard lock(faults_mutex_);
        wake_rel = nextBoundaryLocked(last_wake_rel, slot_rel);
      }
      if (!waiter->sleepUntil(t0 + wake_rel, stop)) {
        return;
      }
      last_wake_rel = wake_rel;

      SlotAction action = SlotAction::Nothing;
      bool keep_copy = false;
      bool now_disconnected = false;
      {
        const std::lock_guard lock(faults_mutex_);
        now_disconnected = disconnectedAtLocked(wake_rel);
        if (wake_rel == slot_rel && !now_disconnected) {
          action = slotActionLocked(slot_rel);
          keep_copy = repeatPendingLocked();
        }
      }
      if (now_disconnected != disconnected) {
        disconnected = now_disconnected;
        if (disconnected) {
          notifyDisconnected("simulated USB disconnect");
        } else {
          notifyReconnected();
        }
      }
      if (wake_rel != slot_rel) {
        continue;  // a disconnect boundary between slots
      }
      ++slot;
      switch (action) {
        case SlotAction::Nothing:
          break;
        case SlotAction::Lose:
          ++sequence;
          break;
        case SlotAction::Resend:
          if (previous) {
            deliverFrame(deepCopy(*previous));
            break;
          }
          [[fallthrough]];  // nothing to resend yet: capture
        case SlotAction::Capture: {
          RgbdFrame frame = generator_->generate(t0 + slot_rel, sequence);
          frame.sequence = sequence;
          frame.timestamp_ns = t0 + slot_rel;
          ++sequence;
          if (keep_copy) {
            previous = deepCopy(frame);
          } else {
            previous.reset();
          }
          deliverFrame(std::move(frame));
          break;
        }
      }
    }
  } catch (const std::exception& e) {
    notifyDisconnected(std::string("frame generator failed: ") + e.what());
  }
}

}  // namespace lenslet::sim

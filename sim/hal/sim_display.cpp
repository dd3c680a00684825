#include "sim/hal/sim_display.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>

#include "hal/settings_reader.h"
#include "pipeline/camera/frame_io.h"

namespace lenslet::sim {
namespace {

constexpr int kMinSize = 8;
constexpr int kMaxSize = 16384;

void checkOptions(const SimDisplayOptions& o) {
  if (o.width < kMinSize || o.width > kMaxSize || o.height < kMinSize || o.height > kMaxSize ||
      !(o.refresh_hz >= 1.0 && o.refresh_hz <= 240.0) || o.dump_every < 0) {
    throw std::invalid_argument("SimDisplay: bad mode or dump options");
  }
  if (o.dump_every > 0 && o.dump_dir.empty()) {
    throw std::invalid_argument("SimDisplay: dump_every needs dump_dir");
  }
  for (const CommitFailure& f : o.commit_failures) {
    if (f.at_ns < 0 || f.count <= 0) {
      throw std::invalid_argument("SimDisplay: commit failure needs at_ns >= 0 and count > 0");
    }
  }
}

std::unique_ptr<hal::Timer> timerOrThrow(hal::Clock& clock) {
  Result<std::unique_ptr<hal::Timer>> timer = clock.createTimer();
  if (!timer) {
    throw std::runtime_error("sim display: " + timer.error().message);
  }
  return std::move(timer).value();
}

std::string padded(uint64_t value, size_t digits) {
  std::string s = std::to_string(value);
  return s.size() >= digits ? s : std::string(digits - s.size(), '0') + s;
}

}  // namespace

SimDisplay::SimDisplay(hal::Clock& clock, SimDisplayOptions options)
    : clock_(clock),
      options_(std::move(options)),
      created_ns_(clock.nowNs()),
      timer_(timerOrThrow(clock)) {
  checkOptions(options_);
  failures_used_.assign(options_.commit_failures.size(), 0);
  if (!options_.dump_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options_.dump_dir, ec);
    if (ec) {
      throw std::runtime_error("sim display: cannot create " + options_.dump_dir.string() + ": " +
                               ec.message());
    }
  }
}

SimDisplay::~SimDisplay() = default;

Result<std::unique_ptr<hal::Display>> SimDisplay::create(const hal::BackendContext& ctx) {
  hal::SettingsReader reader(ctx);
  SimDisplayOptions options;
  std::string dump_dir;
  reader.integer("width", kMinSize, kMaxSize, options.width);
  reader.integer("height", kMinSize, kMaxSize, options.height);
  reader.number("refresh_hz", 1.0, 240.0, options.refresh_hz);
  reader.text("dump_dir", dump_dir);
  reader.integer("dump_every", 0, 1'000'000, options.dump_every);
  reader.tables("faults", [&](hal::SettingsReader& r) {
    std::string kind;
    int64_t at_ms = 0;
    CommitFailure failure;
    if (!r.has("kind")) {
      return r.failTable("needs kind = \"commit_failure\"");
    }
    r.oneOf("kind", {"commit_failure"}, kind);
    r.integer("at_ms", int64_t{0}, int64_t{86'400'000}, at_ms);
    r.integer("count", 1, 1'000'000, failure.count);
    failure.at_ns = at_ms * hal::kNsPerMs;
    options.commit_failures.push_back(failure);
  });
  if (!reader.failed() && options.dump_every > 0 && dump_dir.empty()) {
    reader.fail("dump_every", "needs dump_dir");
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  if (!dump_dir.empty()) {
    options.dump_dir = std::filesystem::path(dump_dir).is_absolute()
                           ? std::filesystem::path(dump_dir)
                           : ctx.base_dir / dump_dir;
    std::error_code ec;
    std::filesystem::create_directories(options.dump_dir, ec);
    if (ec) {
      return Error::configuration(reader.source() + ": " + reader.dotted("dump_dir") +
                                  ": cannot create " + options.dump_dir.string() + ": " +
                                  ec.message());
    }
  }
  return std::unique_ptr<hal::Display>(std::make_unique<SimDisplay>(ctx.clock, std::move(options)));
}

std::vector<hal::DisplayMode> SimDisplay::modes() const {
  std::vector<hal::DisplayMode> list;
  list.push_back({options_.width, options_.height, options_.refresh_hz,
                  hal::modeName(options_.width, options_.height, options_.refresh_hz), true});
  for (const auto& [w, h] : {std::pair{1920, 1080}, std::pair{1280, 720}}) {
    if (w != options_.width || h != options_.height ||
        std::fabs(options_.refresh_hz - 60.0) > 0.01) {
      list.push_back({w, h, 60.0, hal::modeName(w, h, 60.0), false});
    }
  }
  return list;
}

Status SimDisplay::setModeDevice(const hal::DisplayMode& mode) {
  timer_->disarm();
  in_flight_ = false;
  phase_ns_ = clock_.nowNs();
  period_ns_ = 1e9 / mode.refresh_hz;
  return Ok{};
}

int64_t SimDisplay::nextVblankAfter(int64_t t_ns) const {
  if (!(period_ns_ > 0)) {
    throw std::logic_error("SimDisplay::nextVblankAfter before setMode");
  }
  const auto vblank = [this](int64_t k) {
    return phase_ns_ + std::llround(static_cast<double>(k) * period_ns_);
  };
  int64_t k = static_cast<int64_t>(std::floor(static_cast<double>(t_ns - phase_ns_) / period_ns_));
  k = std::max<int64_t>(k, 0);
  while (vblank(k) <= t_ns) {
    ++k;
  }
  return vblank(k);
}

bool SimDisplay::commitShouldFail(int64_t now_ns) {
  if (fail_next_ > 0) {
    --fail_next_;
    return true;
  }
  for (size_t i = 0; i < options_.commit_failures.size(); ++i) {
    const CommitFailure& f = options_.commit_failures[i];
    if (now_ns - created_ns_ >= f.at_ns && failures_used_[i] < f.count) {
      ++failures_used_[i];
      return true;
    }
  }
  return false;
}

Status SimDisplay::commitDevice(const cv::Mat& panel_bgr, uint64_t sequence) {
  const int64_t now = clock_.nowNs();
  if (commitShouldFail(now)) {
    return Error::device("sim display: atomic commit of frame " + std::to_string(sequence) +
                         " failed (injected fault)");
  }
  panel_bgr.copyTo(committed_);
  committed_sequence_ = sequence;
  flip_at_ns_ = nextVblankAfter(now);
  in_flight_ = true;
  timer_->arm(flip_at_ns_);
  return Ok{};
}

std::optional<int64_t> SimDisplay::takeCompletedFlipDevice() {
  if (!in_flight_ || clock_.nowNs() < flip_at_ns_) {
    return std::nullopt;
  }
  timer_->consume();
  in_flight_ = false;
  std::swap(shown_, committed_);
  shown_sequence_ = committed_sequence_;
  ++flips_;
  if (options_.dump_every > 0 && flips_ % static_cast<uint64_t>(options_.dump_every) == 0) {
    dump(shown_, committed_sequence_);
  }
  return flip_at_ns_;
}

void SimDisplay::dump(const cv::Mat& frame, uint64_t sequence) {
  const std::filesystem::path path = options_.dump_dir / ("frame_" + padded(sequence, 8) + ".png");
  const Status written = writeImage(path, frame, /*png_compression_level=*/1);
  if (written) {
    ++dumped_;
    return;
  }
  last_dump_error_ = written.error().message;
  ++dump_failures_;
}

}  // namespace lenslet::sim

#include "hal/display.h"

#include <array>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace lenslet::hal {

std::string modeName(int width, int height, double refresh_hz) {
  std::array<char, 32> buf{};
  const auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), refresh_hz, std::chars_format::general, 6);
  return std::to_string(width) + "x" + std::to_string(height) + "@" +
         std::string(buf.data(), res.ptr);
}

Display::~Display() = default;

Status Display::setMode(const DisplayMode& mode) {
  const std::vector<DisplayMode> offered = modes();
  const DisplayMode* match = nullptr;
  for (const DisplayMode& m : offered) {
    if (m.width == mode.width && m.height == mode.height &&
        std::fabs(m.refresh_hz - mode.refresh_hz) < 0.01) {
      match = &m;
      break;
    }
  }
  if (match == nullptr) {
    std::string list;
    for (const DisplayMode& m : offered) {
      list += (list.empty() ? "" : ", ") + m.name + (m.preferred ? " (preferred)" : "");
    }
    return Error::device("display: no mode " + modeName(mode.width, mode.height, mode.refresh_hz) +
                         "; offered: " + (list.empty() ? "none" : list));
  }
  in_flight_.reset();
  queued_sequence_.reset();
  failed_.clear();
  mode_.reset();
  const DisplayMode chosen = *match;
  Status status = setModeDevice(chosen);
  if (status) {
    mode_ = chosen;
  }
  return status;
}

Status Display::present(const cv::Mat& panel_bgr, uint64_t sequence) {
  if (!mode_) {
    throw std::logic_error("Display::present before setMode");
  }
  if (panel_bgr.type() != CV_8UC3 || panel_bgr.cols != mode_->width ||
      panel_bgr.rows != mode_->height) {
    throw std::invalid_argument("Display::present: frame is " + std::to_string(panel_bgr.cols) +
                                "x" + std::to_string(panel_bgr.rows) + " type " +
                                std::to_string(panel_bgr.type()) + ", the mode needs " +
                                std::to_string(mode_->width) + "x" + std::to_string(mode_->height) +
                                " CV_8UC3");
  }
  ++stats_.presented;
  dropTimedOutFlip();
  if (in_flight_) {
    if (queued_sequence_) {
      ++stats_.replaced;
    }
    panel_bgr.copyTo(queued_);  // reuses queued_'s buffer once warm
    queued_sequence_ = sequence;
    return Ok{};
  }
  Status status = commitDevice(panel_bgr, sequence);
  if (!status) {
    ++stats_.commit_failures;
    return status;
  }
  in_flight_ = sequence;
  return Ok{};
}

std::optional<FlipEvent> Display::takeFlip() {
  if (!failed_.empty()) {
    FlipEvent event = std::move(failed_.front());
    failed_.pop_front();
    return event;
  }
  if (dropTimedOutFlip() && !failed_.empty()) {
    FlipEvent event = std::move(failed_.front());
    failed_.pop_front();
    return event;
  }
  if (!in_flight_) {
    stats_.stale_events += static_cast<uint64_t>(discardEventsDevice());
    return std::nullopt;
  }
  const std::optional<int64_t> timestamp = takeCompletedFlipDevice();
  if (!timestamp) {
    return std::nullopt;
  }
  FlipEvent done{*in_flight_, *timestamp, std::nullopt};
  ++stats_.flips;
  in_flight_.reset();
  commitQueued(*timestamp);
  return done;
}

bool Display::dropTimedOutFlip() {
  if (!in_flight_ || !flipTimedOutDevice()) {
    return false;
  }
  ++stats_.flip_timeouts;
  in_flight_.reset();
  commitQueued(0);
  return true;
}

void Display::commitQueued(int64_t timestamp_ns) {
  if (!queued_sequence_) {
    return;
  }
  const uint64_t sequence = *std::exchange(queued_sequence_, std::nullopt);
  Status status = commitDevice(queued_, sequence);
  if (status) {
    in_flight_ = sequence;
  } else {
    ++stats_.commit_failures;
    failed_.push_back(FlipEvent{sequence, timestamp_ns, status.error()});
  }
}

}  // namespace lenslet::hal

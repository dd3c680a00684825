#include "firmware/panel_presenter.h"

#include <iterator>
#include <utility>

#include <fmt/format.h>

#include "firmware/log.h"
#include "firmware/timers.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/optics/display_geometry.h"

namespace lenslet::firmware {
namespace {

constexpr int64_t kLinkCheckNs = hal::kNsPerSecond;

cv::Rect eiaRectOf(const UnitConfig& config) {
  const DisplayGeometry geometry(config.display);
  return {geometry.eiaOffsetX(), geometry.eiaOffsetY(), geometry.eiaWidth(), geometry.eiaHeight()};
}

}  // namespace

PanelPresenter::PanelPresenter(hal::Display& display, hal::Clock& clock, const UnitConfig& config,
                               std::filesystem::path dump_dir, int dump_every)
    : display_(display),
      clock_(clock),
      link_timer_(makeTimer(clock, "display link")),
      dump_dir_(std::move(dump_dir)),
      dump_every_(dump_every),
      panel_width_px_(config.display.panel_width_px),
      panel_height_px_(config.display.panel_height_px),
      source_(config.source),
      background_rgb_(config.render.background_rgb),
      status_panel_enabled_(config.service.status_panel),
      status_panel_(text_),
      eia_rect_(eiaRectOf(config)) {
  if (!text_.problem().empty()) {
    logWarning("status panel: {}", text_.problem());
  }
}

Status PanelPresenter::setUp() {
  const int width = panel_width_px_;
  const int height = panel_height_px_;
  const auto modes = display_.modes();
  std::string offered;
  const hal::DisplayMode* chosen = nullptr;
  for (const hal::DisplayMode& m : modes) {
    offered += (offered.empty() ? "" : ", ") + m.name + (m.preferred ? " (preferred)" : "");
    // The EIA is placed pixel for pixel, so the mode must be the panel's
    // configured resolution; among equal sizes the preferred (or first) one.
    if (m.width == width && m.height == height &&
        (!chosen || (m.preferred && !chosen->preferred))) {
      chosen = &m;
    }
  }
  logInfo("display: modes offered: {}", offered.empty() ? "none" : offered);
  if (!chosen) {
    return Error::configuration(fmt::format(
        "no mode of {}x{} (panel.width_px x panel.height_px in {}); the display offers: {}", width,
        height, source_.empty() ? "the built-in configuration" : source_,
        offered.empty() ? "none" : offered));
  }
  if (Status s = display_.setMode(*chosen); !s) {
    return s;
  }
  logInfo("display: {} set; EIA {}x{} at ({}, {})", chosen->name, eia_rect_.width, eia_rect_.height,
          eia_rect_.x, eia_rect_.y);
  panel_.create(height, width, CV_8UC3);
  layOutPanel(true);
  up_ = true;
  fault_.clear();
  return Ok{};
}

void PanelPresenter::layOutPanel(bool clear) {
  if (clear) {
    const auto& bg = background_rgb_;
    panel_.setTo(cv::Scalar(bg[2], bg[1], bg[0]));
  }
  status_rect_.reset();
  if (status_panel_enabled_) {
    status_rect_ = statusArea(panel_.size(), eia_rect_);
    if (!status_rect_) {
      logWarning("status panel: no room beside the lens array on a {}x{} panel; not shown",
                 panel_.cols, panel_.rows);
    }
  }
}

void PanelPresenter::reconfigure(const UnitConfig& config) {
  panel_width_px_ = config.display.panel_width_px;
  panel_height_px_ = config.display.panel_height_px;
  source_ = config.source;
  background_rgb_ = config.render.background_rgb;
  status_panel_enabled_ = config.service.status_panel;
  const cv::Rect new_rect = eiaRectOf(config);
  const bool moved = new_rect != eia_rect_;
  if (moved) {
    eia_rect_ = new_rect;
    eia_.release();
  }
  layOutPanel(moved);
}

void PanelPresenter::setEia(cv::Mat eia, std::string preset_name, double depth_mm,
                            ModelMethod method, uint64_t camera_sequence) {
  eia_ = std::move(eia);
  eia_camera_sequence_ = camera_sequence;
  eia_depth_mm_ = depth_mm;
  eia_method_ = method;
  eia_preset_name_ = std::move(preset_name);
}

PresentOutcome PanelPresenter::present(bool new_eia, const StatusLines& status, bool observed) {
  PresentOutcome outcome;
  if (!up_) {
    return outcome;
  }
  if (!display_.currentMode()) {
    // A panel that came back but could not take its mode again.
    if (Status s = setUp(); !s) {
      fault_ = "display: " + s.error().message;
      return outcome;
    }
  }
  if (!eia_.empty()) {
    if (eia_.size() == eia_rect_.size()) {
      eia_.copyTo(panel_(eia_rect_));
    } else {
      outcome.eia_wrong_size = true;
    }
  }
  if (status_rect_) {
    status_panel_.draw(panel_, *status_rect_, status);
  }
  // A refresh that replaces a queued new picture still carries it.
  if (!new_eia && display_.frameQueued() && !in_flight_.empty() &&
      in_flight_.rbegin()->second.new_eia) {
    new_eia = true;
  }
  const uint64_t sequence = ++next_sequence_;
  const bool keep = observed || (new_eia && dump_every_ > 0);
  in_flight_[sequence] = PanelRecord{keep ? panel_.clone() : cv::Mat(),
                                     eia_preset_name_,
                                     eia_depth_mm_,
                                     eia_method_,
                                     status,
                                     new_eia,
                                     eia_camera_sequence_};
  // Only the newest two can still be shown (one in flight, one queued).
  while (in_flight_.size() > 2) {
    in_flight_.erase(in_flight_.begin());
  }
  if (Status s = display_.present(panel_, sequence); !s) {
    in_flight_.erase(sequence);
    if (fault_.empty()) {
      logError("display: {}", s.error().message);
    }
    fault_ = "display: " + s.error().message;
    outcome.commit_failed = true;
  }
  return outcome;
}

void PanelPresenter::onFlips(const std::function<bool(const PresentedFrame&)>& shown) {
  while (auto flip = display_.takeFlip()) {
    const auto record = in_flight_.find(flip->sequence);
    if (flip->error) {
      if (fault_.empty()) {
        logError("display: {}", flip->error->message);
      }
      fault_ = "display: " + flip->error->message;
      if (record != in_flight_.end()) {
        in_flight_.erase(record);
      }
      continue;
    }
    fault_.clear();
    last_flip_ns_ = flip->timestamp_ns;
    if (record == in_flight_.end()) {
      continue;
    }
    const PanelRecord& record_shown = record->second;
    if (record_shown.new_eia) {
      ++presented_;
    }
    PresentedFrame frame;
    frame.new_eia = record_shown.new_eia;
    frame.number = presented_;
    frame.timestamp_ns = flip->timestamp_ns;
    frame.panel = &record_shown.panel;
    frame.eia_rect = eia_rect_;
    frame.preset_name = record_shown.preset_name;
    frame.depth_mm = record_shown.depth_mm;
    frame.method = record_shown.method;
    frame.status = record_shown.status;
    frame.camera_sequence = record_shown.camera_sequence;
    if (record_shown.new_eia && dump_every_ > 0 &&
        presented_ % static_cast<uint64_t>(dump_every_) == 0) {
      dumpFrame(frame);
    }
    const bool go_on = shown(frame);
    in_flight_.erase(in_flight_.begin(), std::next(record));  // `record_shown` is gone from here on
    if (!go_on) {
      return;
    }
  }
}

void PanelPresenter::dumpFrame(const PresentedFrame& frame) {
  if (frame.panel == nullptr || frame.panel->empty()) {
    return;
  }
  const std::string number = fmt::format("{:06d}", frame.number);
  const auto panel_path = dump_dir_ / ("panel-" + number + ".png");
  const auto eia_path = dump_dir_ / ("eia-" + number + ".png");
  Status written = writeImage(panel_path, *frame.panel);
  if (written) {
    written = writeImage(eia_path, (*frame.panel)(frame.eia_rect));
  }
  if (!written) {
    logError("dump: {}", written.error().message);
  }
}

void PanelPresenter::startLinkChecks() {
  link_timer_->arm(clock_.nowNs() + kLinkCheckNs);
}

hal::DisplayLink PanelPresenter::checkLink() {
  if (link_timer_->consume()) {
    link_timer_->arm(clock_.nowNs() + kLinkCheckNs);
  }
  const hal::DisplayLink link = display_.checkLink();
  switch (link) {
    case hal::DisplayLink::Connected:
      break;
    case hal::DisplayLink::Disconnected:
      // Said once per unplugging: the failed commits in between replace the
      // fault's text, so the text cannot tell whether it was said.
      if (!unplugged_) {
        logWarning("display: unplugged; waiting for it to return");
      }
      unplugged_ = true;
      fault_ = "display: unplugged";
      break;
    case hal::DisplayLink::Restored:
      logInfo("display: back; mode set again");
      unplugged_ = false;
      fault_.clear();
      in_flight_.clear();
      break;
  }
  return link;
}

}  // namespace lenslet::firmware

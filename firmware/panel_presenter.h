#pragma once
// Panel presentation: the panel's mode and layout, the EIA and the status
// panel composed on it, the frames in flight to the display, the flips that
// show them, and the dumps of presented frames.
//
// Frames in flight: each present() queues the whole panel under a new
// sequence number; the display shows at most one and holds one more (newest
// wins), so only the newest two records are kept. A flip names the sequence
// it showed; the records up to it are then done. Counted as presented are
// the flips that show a newly rendered EIA; the status panel's own refreshes
// are flips too but not frames.
//
// Threads: the event loop only.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "config/unit_config.h"
#include "firmware/status_panel.h"
#include "firmware/text_renderer.h"
#include "hal/clock.h"
#include "hal/display.h"
#include "pipeline/core/result.h"

namespace lenslet::firmware {

// One presented frame, for observers (tests) and the dump.
struct PresentedFrame {
  bool new_eia = true;  // false: a status refresh (observers only; never dumped or counted)
  uint64_t number = 0;  // 1-based count of presented frames (the last one, for a refresh)
  int64_t timestamp_ns = 0;
  const cv::Mat* panel = nullptr;  // the whole panel as shown
  cv::Rect eia_rect;               // where the lens array's EIA sits on it
  std::string preset_name;
  double depth_mm = 0;  // the preset the EIA was rendered at
  ModelMethod method = ModelMethod::Polygon;
  StatusLines status;            // what the status panel showed
  uint64_t camera_sequence = 0;  // the camera frame the EIA was rendered from
};

// What went wrong in one present() that the service must act on.
struct PresentOutcome {
  bool eia_wrong_size = false;  // the EIA does not fit its rectangle (not drawn)
  bool commit_failed = false;   // the display refused the frame (an unplugged panel?)
};

class PanelPresenter {
 public:
  // dump_every: write panel-/eia-<number>.png into dump_dir for every K-th
  // presented frame; 0 = never. Throws std::runtime_error if the link timer
  // cannot be made.
  PanelPresenter(hal::Display& display, hal::Clock& clock, const UnitConfig& config,
                 std::filesystem::path dump_dir, int dump_every);

  // Sets the mode of the configured panel size (the preferred one among
  // equals) and lays out the panel. A configuration error names the modes
  // the display offers.
  Status setUp();
  // The display was set up once (the service may present).
  bool up() const { return up_; }

  // A new configuration (SIGHUP): the EIA's rectangle, the background and
  // the status panel. A moved rectangle clears the panel and drops the held
  // EIA.
  void reconfigure(const UnitConfig& config);

  // The newest rendered EIA, composed from the next present() on.
  void setEia(cv::Mat eia, std::string preset_name, double depth_mm, ModelMethod method,
              uint64_t camera_sequence = 0);

  // Composes the panel (the newest EIA, `status` in the status area) and
  // queues it. new_eia false: a status refresh of the same picture.
  // `observed`: someone will look at the frame (keep a copy of it).
  PresentOutcome present(bool new_eia, const StatusLines& status, bool observed);

  // Readable when flips completed.
  int eventFd() const { return display_.eventFd(); }
  // Takes the completed flips: counts the new EIAs, dumps, and hands each
  // shown frame to `shown`; stops taking flips when `shown` returns false.
  void onFlips(const std::function<bool(const PresentedFrame&)>& shown);

  // Checks every second whether the panel is still there (link timer).
  void startLinkChecks();
  int linkFd() const { return link_timer_->fd(); }
  // The link timer fired, or a commit failed: re-arms the timer if it was
  // due, and checks the link. Unplugged: a fault until it returns. Restored
  // (the display set its mode again): the frames in flight are gone.
  hal::DisplayLink checkLink();

  // "display: <what is wrong>", or empty.
  const std::string& fault() const { return fault_; }
  uint64_t presented() const { return presented_; }
  int64_t lastFlipNs() const { return last_flip_ns_; }
  bool flipPending() const { return display_.flipPending(); }
  const cv::Rect& eiaRect() const { return eia_rect_; }
  // The panel has a status area (configured, and room for it).
  bool showsStatus() const { return status_rect_.has_value(); }

 private:
  struct PanelRecord {
    cv::Mat panel;  // a copy, kept only while someone wants it (dump, observer)
    std::string preset_name;
    double depth_mm = 0;
    ModelMethod method = ModelMethod::Polygon;
    StatusLines status;
    bool new_eia = false;  // false: a status refresh of the same picture
    uint64_t camera_sequence = 0;
  };

  // Fills the panel with the background (if `clear`) and places the status
  // panel beside the EIA rectangle.
  void layOutPanel(bool clear);
  void dumpFrame(const PresentedFrame& frame);

  hal::Display& display_;
  hal::Clock& clock_;
  std::unique_ptr<hal::Timer> link_timer_;
  const std::filesystem::path dump_dir_;
  const int dump_every_;
  // From the configuration.
  int panel_width_px_ = 0;
  int panel_height_px_ = 0;
  std::string source_;
  std::array<uint8_t, 3> background_rgb_{};
  bool status_panel_enabled_ = true;

  TextRenderer text_;
  StatusPanel status_panel_;

  bool up_ = false;
  cv::Mat panel_;  // composed here, copied by present()
  cv::Rect eia_rect_;
  std::optional<cv::Rect> status_rect_;
  cv::Mat eia_;  // the newest EIA rendered
  std::string eia_preset_name_;
  double eia_depth_mm_ = 0;
  ModelMethod eia_method_ = ModelMethod::Polygon;
  uint64_t eia_camera_sequence_ = 0;
  uint64_t next_sequence_ = 0;
  std::map<uint64_t, PanelRecord> in_flight_;  // by display sequence
  std::string fault_;
  bool unplugged_ = false;  // checkLink() found the panel gone and has not seen it return
  int64_t last_flip_ns_ = 0;
  uint64_t presented_ = 0;  // flips that showed a newly rendered EIA
};

}  // namespace lenslet::firmware

#pragma once
// The display interface: modes, presenting panel frames, and flip
// completions through a pollable fd.
//
// Threads. Everything runs on the event loop thread, which owns the display;
// it is not thread-safe. The render pool hands a finished panel frame to the
// loop, and the loop calls present().
//
// Flip pacing (the base class does it for every backend, after libcamera's
// KMS sink): at most one flip is in flight. present() with nothing in flight
// commits at once; a flip then completes at the next vblank and takeFlip()
// reports it. A present() while a flip is in flight queues the frame, and a
// later present() replaces the queued one (newest wins; stats().replaced
// counts them). When the in-flight flip completes, takeFlip() commits the
// queued frame. KMS offers no mailbox ("1 commit = 1 page flip"), so the
// mailbox lives here.
//
// Consumer contract: whenever eventFd() is readable, call takeFlip() until it
// returns nullopt.
//
// How faults show:
//  - A commit made by present() that fails: present() returns the Error; no
//    FlipEvent for that frame; the screen keeps the previous frame.
//  - A commit of a queued frame (made inside takeFlip()) that fails: a
//    FlipEvent for that sequence with `error` set, returned by the following
//    takeFlip() call (the first returns the flip that completed).
//  - Either way stats().commit_failures counts it, and the next present()
//    tries again.

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"

namespace lenslet::hal {

struct DisplayMode {
  int width = 0;
  int height = 0;
  double refresh_hz = 0;
  std::string name;  // e.g. "3840x2160@60"
  bool preferred = false;
};

// "WxH@R" with R trimmed of trailing zeros, e.g. "3840x2160@60", "1920x1080@59.94".
std::string modeName(int width, int height, double refresh_hz);

struct FlipEvent {
  uint64_t sequence = 0;       // as given to present()
  int64_t timestamp_ns = 0;    // when the flip completed (vblank), on the display's clock
  std::optional<Error> error;  // set: this frame's commit failed and it was never shown
};

// Whether the panel is attached, as checkLink() finds it.
enum class DisplayLink {
  Connected,     // attached and showing our mode
  Disconnected,  // unplugged (or powered off); presents fail until it returns
  Restored,      // came back since the last check, and the mode is set again
};

struct DisplayStats {
  uint64_t presented = 0;  // present() calls that were accepted
  uint64_t flips = 0;      // completed flips
  uint64_t replaced = 0;   // queued frames replaced by a newer present()
  uint64_t commit_failures = 0;
  uint64_t flip_timeouts = 0;  // flips whose completion never came (given up, see takeFlip())
  uint64_t stale_events = 0;   // completions read while no flip was in flight, dropped
};

class Display {
 public:
  virtual ~Display();

  Display(const Display&) = delete;
  Display& operator=(const Display&) = delete;

  // The modes the panel offers, the preferred one flagged.
  // Runs on: event loop.
  virtual std::vector<DisplayMode> modes() const = 0;

  // Selects a mode (matched by width, height and refresh against modes()).
  // Forgets any queued frame and any flip in flight (no FlipEvent for it).
  // An Error names the modes offered, or the device failure.
  // Runs on: event loop.
  Status setMode(const DisplayMode& mode);

  // Runs on: event loop.
  const std::optional<DisplayMode>& currentMode() const { return mode_; }

  // Shows `panel_bgr` (CV_8UC3, exactly the mode's size; copied, so the
  // caller may reuse its buffer at once) at the next vblank, or queues it
  // (see above). Throws std::logic_error before setMode() and
  // std::invalid_argument for a frame of the wrong size or type.
  // Runs on: event loop.
  Status present(const cv::Mat& panel_bgr, uint64_t sequence);

  // Readable when a flip has completed (the DRM fd on KMS).
  // Runs on: event loop.
  virtual int eventFd() const = 0;

  // The next completed (or failed) flip, without blocking. With no flip in
  // flight, whatever made eventFd() readable (a completion that came after
  // its flip was given up) is read and dropped, so a level-triggered loop
  // does not spin on it. A flip whose completion the backend says will not
  // come (flipTimedOutDevice()) is given up here and in present(): it
  // counts in stats().flip_timeouts, and the queued frame goes out.
  // Runs on: event loop.
  std::optional<FlipEvent> takeFlip();

  // Whether a flip is in flight / a frame is queued behind it.
  // Runs on: event loop.
  bool flipPending() const { return in_flight_.has_value(); }
  bool frameQueued() const { return queued_sequence_.has_value(); }

  // Runs on: event loop.
  const DisplayStats& stats() const { return stats_; }

  // Re-reads whether the panel is attached; a backend that can lose its
  // panel (KMS: a connector that hot-unplugs) sets the current mode again
  // when it returns and says Restored once. The service calls it about once
  // a second and after a failed present(). Default: always Connected.
  // Runs on: event loop.
  virtual DisplayLink checkLink() { return DisplayLink::Connected; }

 protected:
  Display() = default;

  // Apply a mode (one of modes()). Cancels whatever flip was in flight.
  // Runs on: event loop.
  virtual Status setModeDevice(const DisplayMode& mode) = 0;

  // Queue one flip to `panel_bgr` (already checked against the mode). Never
  // called while a flip is in flight. The frame must be copied before
  // returning.
  // Runs on: event loop.
  virtual Status commitDevice(const cv::Mat& panel_bgr, uint64_t sequence) = 0;

  // If the flip in flight has completed, consumes the completion and returns
  // its timestamp (this makes eventFd() unreadable again); else nullopt.
  // Runs on: event loop.
  virtual std::optional<int64_t> takeCompletedFlipDevice() = 0;

  // Reads and drops completions while no flip is in flight; returns how many.
  // Default: none.
  // Runs on: event loop.
  virtual int discardEventsDevice() { return 0; }

  // Whether the flip in flight has waited too long for its completion (the
  // backend forgets it then; a late completion is dropped as stale).
  // Default: never.
  // Runs on: event loop.
  virtual bool flipTimedOutDevice() { return false; }

 private:
  std::optional<DisplayMode> mode_;
  std::optional<uint64_t> in_flight_;        // sequence of the committed frame
  std::optional<uint64_t> queued_sequence_;  // a frame waits in queued_
  cv::Mat queued_;
  std::deque<FlipEvent> failed_;  // deferred commit failures, for takeFlip()
  // Gives up a flip in flight that timed out; true if it did.
  bool dropTimedOutFlip();
  // Commits the queued frame, if any (after a flip completed or was given up).
  void commitQueued(int64_t timestamp_ns);
  DisplayStats stats_;
};

}  // namespace lenslet::hal

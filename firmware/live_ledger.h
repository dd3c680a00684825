#pragma once
// The accounts of a live run (`lensletd --bench-live`): each camera frame is
// followed by its sequence from the USB boundary to scanout, and the run is
// summed up as frames shown per second, capture-to-scanout latency and where
// the frames that were never shown were lost.
//
// Events, each at most once per sequence (a repeat is ignored):
//  - arrived: the whole frame reached the host at the USB boundary (capture);
//  - decoded: the camera's decode thread delivered it (depth, colour and
//    registration times of that frame);
//  - rendered: the event loop took its EIA from the render worker (the
//    render's own time);
//  - shown: a flip completed that showed its EIA (scanout).
// A frame that arrived but was never decoded was replaced or lost before the
// decoder (newest raw frame wins, or no colour frame paired); one decoded
// but never rendered was replaced at a hand-off (the camera's mailbox or the
// render worker's); one rendered but never shown was replaced in the
// display's queue.
//
// Threads: not thread-safe; the caller serialises (the live bench holds a
// mutex, since arrival and decode are reported from the camera's threads).

#include <cstdint>
#include <map>
#include <optional>
#include <string>

namespace lenslet::firmware {

struct DecodeTimes {
  double depth_ms = 0;
  double colour_ms = 0;
  double register_ms = 0;
};

struct LiveSummary {
  double seconds = 0;  // the window's length
  double fps = 0;      // frames shown (first flips) in the window, per second
  // Capture (arrival) to scanout (flip) of the frames shown, that arrived in the window.
  double latency_ms_median = 0;
  double latency_ms_p95 = 0;  // nearest rank
  uint64_t frames = 0;        // frames that arrived in the window
  uint64_t shown = 0;         // of those, shown
  uint64_t never_decoded = 0;
  uint64_t replaced_in_handoff = 0;  // decoded, never rendered
  uint64_t never_shown = 0;          // rendered, never shown
  uint64_t dropped() const { return never_decoded + replaced_in_handoff + never_shown; }
  // Medians over the frames of the window that reached each stage.
  double decode_depth_ms = 0;
  double decode_colour_ms = 0;
  double register_ms = 0;
  double render_ms = 0;
  double present_ms = 0;  // EIA taken by the loop -> flip (composition, vblank, queue)
  double camera_period_ms = 0;
  // The stage whose thread takes longest per frame, which bounds the rate:
  // "camera" (the source's period), "decode" (the camera's decode thread:
  // depth + colour + registration), "render" (the render worker and its
  // pool) or "present" (the event loop to scanout).
  std::string limit;
};

class LiveLedger {
 public:
  explicit LiveLedger(double camera_period_ms) : camera_period_ms_(camera_period_ms) {}

  void arrived(uint64_t sequence, int64_t t_ns);
  void decoded(uint64_t sequence, int64_t t_ns, const DecodeTimes& times);
  void rendered(uint64_t sequence, int64_t t_ns, double render_ms);
  void shown(uint64_t sequence, int64_t flip_ns);

  // The frames that arrived in [begin_ns, end_ns). Frames that arrived in
  // the window but are still on their way when it is summed up count as
  // dropped, so sum up some time after end_ns.
  LiveSummary summarize(int64_t begin_ns, int64_t end_ns) const;

 private:
  struct Frame {
    std::optional<int64_t> arrived_ns, decoded_ns, rendered_ns, shown_ns;
    DecodeTimes decode;
    double render_ms = 0;
  };
  std::map<uint64_t, Frame> frames_;
  double camera_period_ms_;
};

// `live fps=<x> latency_ms_median=<y> latency_ms_p95=<z> dropped=<n> of=<m>`
// then the drops by place, the stage medians and the limit, on one line.
std::string liveLine(const LiveSummary& summary);

}  // namespace lenslet::firmware

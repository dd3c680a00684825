#include "firmware/live_ledger.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include <fmt/format.h>

namespace lenslet::firmware {
namespace {

constexpr double kNsPerMs = 1e6;

double median(std::vector<double> v) {
  if (v.empty()) {
    return 0;
  }
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Nearest rank: the smallest value with at least 95 % of the values at or below it.
double percentile95(std::vector<double> v) {
  if (v.empty()) {
    return 0;
  }
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(v.size())));
  return v[std::max<size_t>(rank, 1) - 1];
}

template <typename T>
void setOnce(std::optional<T>& slot, T value) {
  if (!slot) {
    slot = value;
  }
}

}  // namespace

void LiveLedger::arrived(uint64_t sequence, int64_t t_ns) {
  setOnce(frames_[sequence].arrived_ns, t_ns);
}

void LiveLedger::decoded(uint64_t sequence, int64_t t_ns, const DecodeTimes& times) {
  Frame& f = frames_[sequence];
  if (!f.decoded_ns) {
    f.decoded_ns = t_ns;
    f.decode = times;
  }
}

void LiveLedger::rendered(uint64_t sequence, int64_t t_ns, double render_ms) {
  Frame& f = frames_[sequence];
  if (!f.rendered_ns) {
    f.rendered_ns = t_ns;
    f.render_ms = render_ms;
  }
}

void LiveLedger::shown(uint64_t sequence, int64_t flip_ns) {
  setOnce(frames_[sequence].shown_ns, flip_ns);
}

LiveSummary LiveLedger::summarize(int64_t begin_ns, int64_t end_ns) const {
  LiveSummary s;
  s.seconds = static_cast<double>(end_ns - begin_ns) / 1e9;
  s.camera_period_ms = camera_period_ms_;
  std::vector<double> latency, depth, colour, registration, render, present;
  uint64_t flips_in_window = 0;
  for (const auto& [sequence, f] : frames_) {
    if (f.shown_ns && *f.shown_ns >= begin_ns && *f.shown_ns < end_ns) {
      ++flips_in_window;
    }
    if (!f.arrived_ns || *f.arrived_ns < begin_ns || *f.arrived_ns >= end_ns) {
      continue;
    }
    ++s.frames;
    if (!f.decoded_ns) {
      ++s.never_decoded;
      continue;
    }
    depth.push_back(f.decode.depth_ms);
    colour.push_back(f.decode.colour_ms);
    registration.push_back(f.decode.register_ms);
    if (!f.rendered_ns) {
      ++s.replaced_in_handoff;
      continue;
    }
    render.push_back(f.render_ms);
    if (!f.shown_ns) {
      ++s.never_shown;
      continue;
    }
    ++s.shown;
    present.push_back(static_cast<double>(*f.shown_ns - *f.rendered_ns) / kNsPerMs);
    latency.push_back(static_cast<double>(*f.shown_ns - *f.arrived_ns) / kNsPerMs);
  }
  s.fps = s.seconds > 0 ? static_cast<double>(flips_in_window) / s.seconds : 0;
  s.latency_ms_median = median(latency);
  s.latency_ms_p95 = percentile95(latency);
  s.decode_depth_ms = median(depth);
  s.decode_colour_ms = median(colour);
  s.register_ms = median(registration);
  s.render_ms = median(render);
  s.present_ms = median(present);
  // Each of these runs on its own thread, so the slowest bounds the rate.
  const std::array<std::pair<const char*, double>, 4> stages{{
      {"camera", s.camera_period_ms},
      {"decode", s.decode_depth_ms + s.decode_colour_ms + s.register_ms},
      {"render", s.render_ms},
      {"present", s.present_ms},
  }};
  s.limit = std::max_element(stages.begin(), stages.end(), [](const auto& a, const auto& b) {
              return a.second < b.second;
            })->first;
  return s;
}

std::string liveLine(const LiveSummary& s) {
  return fmt::format(
      "live fps={:.2f} latency_ms_median={:.1f} latency_ms_p95={:.1f} dropped={} of={} "
      "never_decoded={} replaced_in_handoff={} never_shown={} decode_depth_ms={:.2f} "
      "decode_colour_ms={:.2f} register_ms={:.2f} render_ms={:.2f} present_ms={:.2f} "
      "camera_period_ms={:.2f} limit={}",
      s.fps, s.latency_ms_median, s.latency_ms_p95, s.dropped(), s.frames, s.never_decoded,
      s.replaced_in_handoff, s.never_shown, s.decode_depth_ms, s.decode_colour_ms, s.register_ms,
      s.render_ms, s.present_ms, s.camera_period_ms, s.limit);
}

}  // namespace lenslet::firmware

// The live bench's accounts on known schedules: frames shown per second,
// capture-to-scanout latency (median, nearest-rank 95th percentile) and
// where the others were lost, for a renderer that takes 2.5 camera periods
// and for losses at each place.

#include "firmware/live_ledger.h"

#include <cstdint>
#include <string>

#include <gtest/gtest.h>

namespace lenslet::firmware {
namespace {

constexpr int64_t kMs = 1'000'000;

// The service's rules, worked by hand for a camera period of 40 ms, 10 ms of
// decoding, a render of 100 ms (2.5 periods) and a vblank every 20 ms:
// frame k arrives at 40k and is decoded at 40k + 10; the render worker keeps
// only the newest waiting frame and, when it finishes one, takes it at once
// (before a frame decoded at that same instant); the EIA is shown at the
// first vblank strictly after the render ends.
//
//   render F0 10-110   -> flip 120, latency 120   (F1 replaced by F2)
//   render F2 110-210  -> flip 220, latency 140   (F3 replaced by F4)
//   render F4 210-310  -> flip 320, latency 160   (F5 decoded at 210 waits, F6, F7 replace it)
//   render F7 310-410  -> flip 420, latency 140   (F8 replaced by F9)
//   render F9 410-510  -> flip 520, latency 160
LiveLedger slowRendererSchedule() {
  LiveLedger ledger(40.0);
  for (uint64_t k = 0; k < 10; ++k) {
    const int64_t arrival = static_cast<int64_t>(40 * k) * kMs;
    ledger.arrived(k, arrival);
    ledger.decoded(k, arrival + 10 * kMs, {6.0, 3.0, 1.0});
  }
  const struct {
    uint64_t frame;
    int64_t render_end_ms, flip_ms;
  } shown[] = {{0, 110, 120}, {2, 210, 220}, {4, 310, 320}, {7, 410, 420}, {9, 510, 520}};
  for (const auto& s : shown) {
    ledger.rendered(s.frame, s.render_end_ms * kMs, 100.0);
    ledger.shown(s.frame, s.flip_ms * kMs);
  }
  return ledger;
}

TEST(LiveLedger, RendererOfTwoAndAHalfPeriodsFromTheStart) {
  const LiveSummary s = slowRendererSchedule().summarize(0, 400 * kMs);
  EXPECT_EQ(s.frames, 10u);  // F0..F9 arrived in [0, 400)
  EXPECT_EQ(s.shown, 5u);
  EXPECT_EQ(s.dropped(), 5u);
  EXPECT_EQ(s.replaced_in_handoff, 5u);  // F1, F3, F5, F6, F8
  EXPECT_EQ(s.never_decoded, 0u);
  EXPECT_EQ(s.never_shown, 0u);
  // Latencies 120, 140, 160, 140, 160.
  EXPECT_DOUBLE_EQ(s.latency_ms_median, 140.0);
  EXPECT_DOUBLE_EQ(s.latency_ms_p95, 160.0);
  // Flips at 120, 220 and 320 fall in the 0.4 s window.
  EXPECT_DOUBLE_EQ(s.fps, 3 / 0.4);
  EXPECT_DOUBLE_EQ(s.render_ms, 100.0);
  EXPECT_DOUBLE_EQ(s.present_ms, 10.0);  // every render ends 10 ms before a vblank
  EXPECT_DOUBLE_EQ(s.decode_depth_ms, 6.0);
  EXPECT_DOUBLE_EQ(s.decode_colour_ms, 3.0);
  EXPECT_DOUBLE_EQ(s.register_ms, 1.0);
  EXPECT_EQ(s.limit, "render");  // 100 ms against a 40 ms period and 10 ms of decoding
}

TEST(LiveLedger, RendererOfTwoAndAHalfPeriodsInSteadyState) {
  // Arrivals in [100, 500): F3..F9, of which F4, F7 and F9 are shown.
  const LiveSummary s = slowRendererSchedule().summarize(100 * kMs, 500 * kMs);
  EXPECT_EQ(s.frames, 7u);
  EXPECT_EQ(s.shown, 3u);
  EXPECT_EQ(s.replaced_in_handoff, 4u);          // F3, F5, F6, F8
  EXPECT_DOUBLE_EQ(s.latency_ms_median, 160.0);  // 160, 140, 160
  EXPECT_DOUBLE_EQ(s.latency_ms_p95, 160.0);
  // One flip per render: 120, 220, 320, 420 in the window, 10 a second.
  EXPECT_DOUBLE_EQ(s.fps, 10.0);
  EXPECT_NE(liveLine(s).find("live fps=10.00 latency_ms_median=160.0 latency_ms_p95=160.0 "
                             "dropped=4 of=7 never_decoded=0 replaced_in_handoff=4 never_shown=0"),
            std::string::npos)
      << liveLine(s);
  EXPECT_NE(liveLine(s).find("limit=render"), std::string::npos);
}

TEST(LiveLedger, EachPlaceOfLossIsCountedOnce) {
  LiveLedger ledger(33.0);
  // F0 shown; F1 never decoded (its raw frame was replaced); F2 decoded, never
  // rendered; F3 rendered but replaced in the display's queue by F4, which
  // finished within the same vblank interval.
  for (uint64_t k = 0; k < 5; ++k) {
    ledger.arrived(k, static_cast<int64_t>(33 * k) * kMs);
  }
  for (uint64_t k : {0, 2, 3, 4}) {
    ledger.decoded(k, static_cast<int64_t>(33 * k + 5) * kMs, {4.0, 2.0, 1.0});
  }
  ledger.rendered(0, 20 * kMs, 15.0);
  ledger.shown(0, 25 * kMs);
  ledger.shown(0, 50 * kMs);  // a later flip of the same EIA (a status refresh) is not its scanout
  ledger.rendered(3, 120 * kMs, 15.0);
  ledger.rendered(4, 140 * kMs, 15.0);
  ledger.shown(4, 150 * kMs);
  const LiveSummary s = ledger.summarize(0, 200 * kMs);
  EXPECT_EQ(s.frames, 5u);
  EXPECT_EQ(s.shown, 2u);
  EXPECT_EQ(s.never_decoded, 1u);
  EXPECT_EQ(s.replaced_in_handoff, 1u);
  EXPECT_EQ(s.never_shown, 1u);
  EXPECT_EQ(s.dropped(), 3u);
  // Latencies 25 (F0) and 150 - 132 = 18 (F4); p95 of two is the larger.
  EXPECT_DOUBLE_EQ(s.latency_ms_median, 21.5);
  EXPECT_DOUBLE_EQ(s.latency_ms_p95, 25.0);
  EXPECT_DOUBLE_EQ(s.fps, 2 / 0.2);
  EXPECT_DOUBLE_EQ(s.present_ms, 7.5);  // 5 (F0) and 10 (F4)
  // 15 ms of render and 7 of decoding are below the 33 ms period.
  EXPECT_EQ(s.limit, "camera");
}

TEST(LiveLedger, FramesOutsideTheWindowAreLeftOut) {
  LiveLedger ledger(33.0);
  ledger.arrived(7, 5 * kMs);  // before the window
  ledger.decoded(7, 10 * kMs, {30.0, 20.0, 5.0});
  ledger.rendered(7, 20 * kMs, 9.0);
  ledger.shown(7, 30 * kMs);     // its flip is in the window: it counts in fps only
  ledger.arrived(8, 300 * kMs);  // after
  const LiveSummary s = ledger.summarize(25 * kMs, 125 * kMs);
  EXPECT_EQ(s.frames, 0u);
  EXPECT_EQ(s.dropped(), 0u);
  EXPECT_DOUBLE_EQ(s.fps, 10.0);
  EXPECT_DOUBLE_EQ(s.latency_ms_median, 0.0);
  EXPECT_EQ(s.limit, "camera");  // nothing measured in the window
}

}  // namespace
}  // namespace lenslet::firmware

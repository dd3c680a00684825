#include <cstdint>
#include <stdexcept>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hal/debouncer.h"

namespace lenslet::hal {
namespace {

constexpr int64_t kMs = 1'000'000;
const DebounceConfig kConfig{20 * kMs, 1000 * kMs};

using Events = std::vector<std::pair<ButtonAction, int64_t>>;

Events collect(Debouncer& d) {
  Events out;
  for (const DebounceEvent& e : d.takeEvents()) {
    out.emplace_back(e.action, e.timestamp_ns);
  }
  return out;
}

// Feeds (time, level) edges, then advances to `until`.
Events run(Debouncer& d, const std::vector<std::pair<int64_t, bool>>& edges, int64_t until) {
  for (const auto& [t, level] : edges) {
    d.edge(t, level);
  }
  d.advance(until);
  return collect(d);
}

TEST(HalDebouncer, BounceTrainWithinSettleTimeIsOnePressAndOneRelease) {
  Debouncer d(kConfig);
  // Press at 100 ms with 5 bounces in 4 ms; release at 300 ms with 4 bounces.
  const Events events = run(d,
                            {{100 * kMs, true},
                             {100 * kMs + 400'000, false},
                             {101 * kMs, true},
                             {102 * kMs, false},
                             {103 * kMs, true},
                             {104 * kMs, true},  // a repeated level (a lost edge)
                             {300 * kMs, false},
                             {300 * kMs + 700'000, true},
                             {301 * kMs, false},
                             {302 * kMs, true},
                             {303 * kMs, false}},
                            1000 * kMs);
  const Events expected = {{ButtonAction::Press, 100 * kMs}, {ButtonAction::Release, 300 * kMs}};
  EXPECT_EQ(events, expected);
  EXPECT_FALSE(d.pressed());
}

TEST(HalDebouncer, DecidesOnlyAfterTheLevelSettles) {
  Debouncer d(kConfig);
  d.edge(100 * kMs, true);
  d.edge(103 * kMs, false);
  d.edge(104 * kMs, true);
  EXPECT_EQ(d.nextDeadline(), 124 * kMs);  // last edge + settle
  d.advance(124 * kMs - 1);
  EXPECT_TRUE(collect(d).empty());
  EXPECT_FALSE(d.pressed());
  d.advance(124 * kMs);
  EXPECT_EQ(collect(d), (Events{{ButtonAction::Press, 100 * kMs}}));  // stamped at the first edge
  EXPECT_TRUE(d.pressed());
}

TEST(HalDebouncer, GlitchShorterThanSettleTimeIsIgnored) {
  Debouncer d(kConfig);
  EXPECT_TRUE(run(d, {{100 * kMs, true}, {105 * kMs, false}}, 1000 * kMs).empty());
  EXPECT_FALSE(d.pressed());
  EXPECT_FALSE(d.nextDeadline().has_value());
}

TEST(HalDebouncer, PressHeldPastThresholdYieldsLongPressOnce) {
  Debouncer d(kConfig);
  d.edge(100 * kMs, true);
  d.advance(500 * kMs);
  EXPECT_EQ(collect(d), (Events{{ButtonAction::Press, 100 * kMs}}));
  EXPECT_EQ(d.nextDeadline(), 1100 * kMs);
  d.advance(1100 * kMs - 1);
  EXPECT_TRUE(collect(d).empty());
  d.advance(1100 * kMs);
  EXPECT_EQ(collect(d), (Events{{ButtonAction::LongPress, 1100 * kMs}}));
  // Held for much longer, and a glitch while held: still only once.
  d.edge(2000 * kMs, false);
  d.edge(2001 * kMs, true);
  d.advance(5000 * kMs);
  EXPECT_TRUE(collect(d).empty());
  EXPECT_FALSE(d.nextDeadline().has_value());
  d.edge(6000 * kMs, false);
  d.advance(7000 * kMs);
  EXPECT_EQ(collect(d), (Events{{ButtonAction::Release, 6000 * kMs}}));
}

TEST(HalDebouncer, ShortPressHasNoLongPress) {
  Debouncer d(kConfig);
  const Events events = run(d, {{100 * kMs, true}, {600 * kMs, false}}, 5000 * kMs);
  EXPECT_EQ(events, (Events{{ButtonAction::Press, 100 * kMs}, {ButtonAction::Release, 600 * kMs}}));
}

TEST(HalDebouncer, ReleaseBurstJustBeforeThresholdCancelsLongPress) {
  Debouncer d(kConfig);
  // The release starts 1 ms before the threshold and settles after it: the
  // decision waits, and the release wins.
  const Events events =
      run(d, {{100 * kMs, true}, {1099 * kMs, false}, {1101 * kMs, true}, {1102 * kMs, false}},
          5000 * kMs);
  EXPECT_EQ(events,
            (Events{{ButtonAction::Press, 100 * kMs}, {ButtonAction::Release, 1099 * kMs}}));
}

TEST(HalDebouncer, GlitchAcrossThresholdStillYieldsLongPress) {
  Debouncer d(kConfig);
  const Events events =
      run(d, {{100 * kMs, true}, {1099 * kMs, false}, {1101 * kMs, true}}, 5000 * kMs);
  EXPECT_EQ(events,
            (Events{{ButtonAction::Press, 100 * kMs}, {ButtonAction::LongPress, 1100 * kMs}}));
}

TEST(HalDebouncer, TwoPressesFurtherApartThanSettleTimeAreTwo) {
  Debouncer d(kConfig);
  // Press, release, press again: each quiet for more than 20 ms.
  const Events events = run(d,
                            {{100 * kMs, true},
                             {150 * kMs, false},
                             {175 * kMs, true},
                             {176 * kMs, false},
                             {177 * kMs, true},
                             {230 * kMs, false}},
                            1000 * kMs);
  const Events expected = {{ButtonAction::Press, 100 * kMs},
                           {ButtonAction::Release, 150 * kMs},
                           {ButtonAction::Press, 175 * kMs},
                           {ButtonAction::Release, 230 * kMs}};
  EXPECT_EQ(events, expected);
}

TEST(HalDebouncer, ChangesCloserThanSettleTimeMergeIntoOneBurst) {
  Debouncer d(kConfig);
  // A press and release 10 ms apart never settle pressed: nothing happens.
  EXPECT_TRUE(run(d, {{100 * kMs, true}, {110 * kMs, false}}, 1000 * kMs).empty());
}

TEST(HalDebouncer, LateAdvanceGivesTheSameTimestamps) {
  Debouncer step(kConfig);
  Debouncer late(kConfig);
  const std::vector<std::pair<int64_t, bool>> edges = {
      {100 * kMs, true}, {102 * kMs, false}, {103 * kMs, true}, {1500 * kMs, false}};
  Events stepped;
  size_t next = 0;
  for (int64_t t = 0; t <= 3000 * kMs; t += kMs) {
    while (next < edges.size() && edges[next].first <= t) {
      step.edge(edges[next].first, edges[next].second);
      ++next;
    }
    step.advance(t);
    for (const auto& e : collect(step)) {
      stepped.push_back(e);
    }
  }
  EXPECT_EQ(run(late, edges, 3000 * kMs), stepped);
  EXPECT_EQ(stepped.size(), 3u);  // Press, LongPress, Release
}

TEST(HalDebouncer, HeldAtStartHasNoLongPressButReleases) {
  Debouncer d(kConfig, /*pressed=*/true);
  EXPECT_TRUE(d.pressed());
  EXPECT_FALSE(d.nextDeadline().has_value());
  EXPECT_EQ(run(d, {{5000 * kMs, false}}, 6000 * kMs),
            (Events{{ButtonAction::Release, 5000 * kMs}}));
}

TEST(HalDebouncer, RefusesNonsenseConfig) {
  EXPECT_THROW(Debouncer(DebounceConfig{0, kMs}), std::invalid_argument);
  EXPECT_THROW(Debouncer(DebounceConfig{20 * kMs, 20 * kMs}), std::invalid_argument);
}

}  // namespace
}  // namespace lenslet::hal

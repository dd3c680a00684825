// A still scene on the simulated Kinect v2 gives a steady picture once the
// temporal depth filter is on: consecutive CIIRs at the preset plane agree
// to 35 dB or better, clearly more than without the filter.

#include <gtest/gtest.h>

#include "sim/world/flicker.h"
#include "sim/world/scene_description.h"

namespace lenslet::sim {
namespace {

TEST(SimWorldFlicker, TheTemporalFilterSteadiesAStillScene) {
  auto scene = builtinScene("basic");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto kinect = defaultKinect2SimSpec();
  ASSERT_TRUE(kinect.ok()) << kinect.error().message;
  kinect->render_color = true;
  ThreadPool pool(2);
  FlickerSetup setup;
  setup.mapping.scale = ScaleMode::Paper;
  setup.mapping.near_mm = 500.0;
  setup.mapping.far_mm = 2000.0;
  setup.frames = 5;
  const Flicker flicker = measureFlicker(*scene, *kinect, setup, TemporalFilterSpec{}, pool);
  RecordProperty("filtered_db", std::to_string(flicker.filtered_db));
  RecordProperty("unfiltered_db", std::to_string(flicker.unfiltered_db));
  std::printf("flicker basic: %.1f dB filtered, %.1f dB unfiltered\n", flicker.filtered_db,
              flicker.unfiltered_db);
  EXPECT_GE(flicker.filtered_db, 35.0);
  // Most of what is left is the silhouettes' flying pixels, new every frame.
  EXPECT_GT(flicker.filtered_db, flicker.unfiltered_db + 1.0);
}

}  // namespace
}  // namespace lenslet::sim

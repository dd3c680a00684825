// measureSubject (pipeline/optics/display_mapping.h) on hand-built depth
// grids: which pixels count, and the median and 2nd / 98th percentiles of
// their camera-frame points (docs/spec/optics.md §6).
#include <optional>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/optics/display_mapping.h"

namespace lenslet {
namespace {

// A pinhole camera, fx = fy = 100, principal point at (cx, cy).
// The paper's working range, named (the kiosk default's far limit is 2 m).
MappingSpec paperRange() {
  MappingSpec spec;
  spec.near_mm = 500;
  spec.far_mm = 4500;
  return spec;
}

Intrinsics pinhole(int width, int height, double cx, double cy) {
  Intrinsics c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 100;
  c.cx = cx;
  c.cy = cy;
  return c;
}

TEST(MeasureSubject, StatisticsOfTheValidSampledPoints) {
  // 5 x 5, principal point (2, 2). Points are taken from every second pixel
  // in each direction, (0|2|4, 0|2|4); the pixels between have no depth, so
  // the statistics do not depend on that sampling.
  const Intrinsics camera = pinhole(5, 5, 2, 2);
  cv::Mat depth(5, 5, CV_32FC1, cv::Scalar(0));
  depth.at<float>(0, 0) = 1000;  // (X, Y) = (-20, -20)
  depth.at<float>(0, 2) = 1200;  // (0, -24)
  depth.at<float>(0, 4) = 0;     // no depth
  depth.at<float>(2, 0) = 5000;  // beyond far_mm (4500)
  depth.at<float>(2, 2) = 1500;  // (0, 0)
  depth.at<float>(2, 4) = 2000;  // (40, 0)
  depth.at<float>(4, 0) = 400;   // before near_mm (500)
  depth.at<float>(4, 2) = 1100;  // (0, 22)
  depth.at<float>(4, 4) = 3000;  // (60, 60)
  const DepthRayTable rays(camera);
  const std::optional<SubjectStats> stats = measureSubject(depth, rays, paperRange());
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->valid_points, 6u);
  // Six values, nearest rank: the 2 % and 98 % percentiles are the smallest
  // and the largest, the median the fourth smallest (rank round(2.5) = 3).
  // X: -20 0 0 0 40 60; Y: -24 -20 0 0 22 60; Z: 1000 1100 1200 1500 2000 3000.
  EXPECT_DOUBLE_EQ(stats->lo_mm.x, -20.0);
  EXPECT_DOUBLE_EQ(stats->hi_mm.x, 60.0);
  EXPECT_DOUBLE_EQ(stats->median_mm.x, 0.0);
  EXPECT_DOUBLE_EQ(stats->lo_mm.y, -24.0);
  EXPECT_DOUBLE_EQ(stats->hi_mm.y, 60.0);
  EXPECT_DOUBLE_EQ(stats->median_mm.y, 0.0);
  EXPECT_DOUBLE_EQ(stats->lo_mm.z, 1000.0);
  EXPECT_DOUBLE_EQ(stats->hi_mm.z, 3000.0);
  EXPECT_DOUBLE_EQ(stats->median_mm.z, 1500.0);
}

TEST(MeasureSubject, TheWorkingRangeDecidesWhatCounts) {
  const Intrinsics camera = pinhole(5, 5, 2, 2);
  cv::Mat depth(5, 5, CV_32FC1, cv::Scalar(0));
  depth.at<float>(2, 2) = 1500;
  depth.at<float>(2, 4) = 2000;
  const DepthRayTable rays(camera);
  MappingSpec spec = paperRange();
  spec.near_mm = 1600;
  const std::optional<SubjectStats> stats = measureSubject(depth, rays, spec);
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->valid_points, 1u);
  EXPECT_DOUBLE_EQ(stats->median_mm.x, 40.0);
  EXPECT_DOUBLE_EQ(stats->median_mm.z, 2000.0);

  spec.far_mm = 1900;  // nothing left between near and far
  EXPECT_FALSE(measureSubject(depth, rays, spec).has_value());
  // A frame without any depth has no subject either.
  EXPECT_FALSE(
      measureSubject(cv::Mat(5, 5, CV_32FC1, cv::Scalar(0)), rays, MappingSpec{}).has_value());
}

TEST(MeasureSubject, OneOutlierAtEachEndLiesOutsideThePercentiles) {
  // One row of 101 pixels, 51 sampled (even u): 49 at 1000 mm, one at
  // 600 mm and one at 4000 mm. The 2 % rank is round(0.02 * 50) = 1 and the
  // 98 % rank round(0.98 * 50) = 49: both land on 1000 mm.
  const Intrinsics camera = pinhole(101, 1, 50, 0);
  cv::Mat depth(1, 101, CV_32FC1, cv::Scalar(1000));
  depth.at<float>(0, 10) = 600;
  depth.at<float>(0, 90) = 4000;
  const DepthRayTable rays(camera);
  const std::optional<SubjectStats> stats = measureSubject(depth, rays, paperRange());
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->valid_points, 51u);
  EXPECT_DOUBLE_EQ(stats->lo_mm.z, 1000.0);
  EXPECT_DOUBLE_EQ(stats->hi_mm.z, 1000.0);
  EXPECT_DOUBLE_EQ(stats->median_mm.z, 1000.0);
  // X = (u - 50) z / 100: -500 .. 500 in steps of 20 at 1000 mm, except
  // u = 10 (600 mm: -240 instead of -400) and u = 90 (4000 mm: 1600 instead
  // of 400). Rank 1 is u = 2 (-480); rank 49, below the 1600, is u = 100
  // (500); the median stays at u = 50.
  EXPECT_DOUBLE_EQ(stats->lo_mm.x, -480.0);
  EXPECT_DOUBLE_EQ(stats->hi_mm.x, 500.0);
  EXPECT_DOUBLE_EQ(stats->median_mm.x, 0.0);
}

}  // namespace
}  // namespace lenslet

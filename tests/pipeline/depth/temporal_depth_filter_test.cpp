// The temporal depth filter: a still surface goes still, a change beyond the
// noise is followed at once, a steady motion is tracked without lag.

#include "pipeline/depth/temporal_depth_filter.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace lenslet {
namespace {

constexpr int kW = 64, kH = 48;

cv::Mat plane(float depth_mm) {
  return cv::Mat(kH, kW, CV_32FC1, cv::Scalar(depth_mm));
}

// The plane with the Kinect v2's axial noise at its depth, rounded to mm as
// the camera sends it.
cv::Mat noisy(const cv::Mat& truth, std::mt19937& rng) {
  cv::Mat out = truth.clone();
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      float& z = out.at<float>(y, x);
      std::normal_distribution<float> n(0.0f, kinect2AxialNoiseMm(z));
      z = std::round(z + n(rng));
    }
  }
  return out;
}

// Mean over pixels of the standard deviation over frames [from, frames.size()).
double temporalStd(const std::vector<cv::Mat>& frames, size_t from) {
  double sum = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      double m = 0, m2 = 0;
      for (size_t k = from; k < frames.size(); ++k) {
        const double v = frames[k].at<float>(y, x);
        m += v;
        m2 += v * v;
      }
      const double n = static_cast<double>(frames.size() - from);
      sum += std::sqrt(std::max(0.0, m2 / n - (m / n) * (m / n)));
    }
  }
  return sum / (kW * kH);
}

TEST(TemporalDepthFilter, NoiseModelIsTheKinect2Fit) {
  // 1.5 - 0.5 z + 0.3 z^2 (z in m): 1.3 mm at 1 m, 2.7 mm at 3 m, floor 1 mm.
  EXPECT_NEAR(kinect2AxialNoiseMm(1000.0f), 1.3f, 1e-5);
  EXPECT_NEAR(kinect2AxialNoiseMm(3000.0f), 2.7f, 1e-5);
  EXPECT_NEAR(kinect2AxialNoiseMm(4500.0f), 5.325f, 1e-4);
  EXPECT_NEAR(kinect2AxialNoiseMm(100.0f), 1.453f, 1e-4);
  EXPECT_GE(kinect2AxialNoiseMm(1700.0f), 1.0f);
}

TEST(TemporalDepthFilter, AStillSurfaceGoesStill) {
  std::mt19937 rng(5);
  TemporalDepthFilter filter(TemporalFilterSpec{});
  const cv::Mat truth = plane(1500.0f);
  std::vector<cv::Mat> raw, filtered;
  for (int k = 0; k < 60; ++k) {
    raw.push_back(noisy(truth, rng));
    filtered.push_back(filter.apply(raw.back()));
  }
  const double raw_std = temporalStd(raw, 20);
  const double filtered_std = temporalStd(filtered, 20);
  // alpha = 0.15: the tracker keeps 0.34 of the noise's deviation.
  EXPECT_GT(raw_std, 1.0);
  EXPECT_LT(filtered_std, 0.45 * raw_std) << raw_std << " -> " << filtered_std;
  // ... and stays on the surface (no drift).
  EXPECT_NEAR(cv::mean(filtered.back())[0], 1500.0, 0.5);
  // Few pixels take the reset path on noise alone (3 sigma: ~0.3 %).
  EXPECT_LT(filter.lastResets(), static_cast<size_t>(0.02 * kW * kH));
}

// A step beyond the noise is shown one frame late: a single outlier could be
// a flying pixel, a second one in a row is real.
TEST(TemporalDepthFilter, AStepIsFollowedOneFrameLate) {
  TemporalDepthFilter filter(TemporalFilterSpec{});
  for (int k = 0; k < 10; ++k) {
    filter.apply(plane(1200.0f));
  }
  EXPECT_EQ(cv::norm(filter.apply(plane(1150.0f)), plane(1200.0f), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(filter.apply(plane(1150.0f)), plane(1150.0f), cv::NORM_INF), 0.0);
  EXPECT_EQ(filter.lastResets(), static_cast<size_t>(kW * kH));
  // ... and then stays there (no velocity from a step that stopped).
  EXPECT_LT(cv::norm(filter.apply(plane(1150.0f)), plane(1150.0f), cv::NORM_INF), 1e-3);
}

// A flying pixel (one frame far off, as at a silhouette) is not shown.
TEST(TemporalDepthFilter, ALoneOutlierIsNotShown) {
  TemporalDepthFilter filter(TemporalFilterSpec{});
  for (int k = 0; k < 10; ++k) {
    filter.apply(plane(1000.0f));
  }
  cv::Mat flying = plane(1000.0f);
  flying.at<float>(20, 30) = 1400.0f;
  EXPECT_FLOAT_EQ(filter.apply(flying).at<float>(20, 30), 1000.0f);
  EXPECT_FLOAT_EQ(filter.apply(plane(1000.0f)).at<float>(20, 30), 1000.0f);
}

// A visitor stepping toward the unit at 0.45 m/s moves 15 mm a frame: shown
// one frame late when the motion starts, then where they are.
TEST(TemporalDepthFilter, FastMotionLagsAtMostOneFrame) {
  std::mt19937 rng(11);
  TemporalDepthFilter filter(TemporalFilterSpec{});
  constexpr float kStep = 15.0f;
  for (int k = 0; k < 30; ++k) {
    const cv::Mat truth = plane(1800.0f - kStep * static_cast<float>(k));
    const double shown = cv::mean(filter.apply(noisy(truth, rng)))[0];
    const double error = std::abs(shown - cv::mean(truth)[0]);
    if (k == 1) {
      EXPECT_LT(error, kStep + 1.0) << "more than one frame behind at the start";
    } else {
      // Well within one frame's stride: where they are, not where they were.
      EXPECT_LT(error, 0.25 * kStep) << "frame " << k;
    }
  }
}

// A slow sway (1 mm a frame, below the noise) is tracked by the velocity
// term: once settled, the picture is less than one frame's motion behind.
TEST(TemporalDepthFilter, SlowMotionLagsLessThanOneFrame) {
  std::mt19937 rng(3);
  TemporalDepthFilter filter(TemporalFilterSpec{});
  double worst = 0;
  for (int k = 0; k < 90; ++k) {
    const cv::Mat truth = plane(1000.0f + 1.0f * static_cast<float>(k));
    const cv::Mat out = filter.apply(noisy(truth, rng));
    if (k >= 40) {
      worst = std::max(worst, std::abs(cv::mean(out)[0] - cv::mean(truth)[0]));
    }
  }
  EXPECT_LT(worst, 1.0);  // 1 mm = one frame of this motion
}

// A hole the size of a region (a visitor stepping out of range) is shown one
// frame late, like any change; a lone pixel without depth (a dropout, a
// mixed pixel the camera rejected) is held for two frames, then shown.
TEST(TemporalDepthFilter, AHoleIsShownOneFrameLateALonePixelIsHeld) {
  TemporalDepthFilter filter(TemporalFilterSpec{});
  for (int k = 0; k < 5; ++k) {
    filter.apply(plane(900.0f));
  }
  cv::Mat holed = plane(900.0f);
  holed.at<float>(10, 10) = 0.0f;
  holed(cv::Rect(30, 20, 8, 8)).setTo(0.0f);
  const cv::Rect region(30, 20, 8, 8);
  // The first frame: nothing shown yet, a single frame could be a dropout.
  cv::Mat out = filter.apply(holed);
  EXPECT_FLOAT_EQ(out.at<float>(10, 10), 900.0f);
  EXPECT_EQ(cv::countNonZero(out(region)), 64);
  // One frame late: the region, but for its four corners (three of their
  // neighbours have no depth, fewer than min_hole_support = 4).
  out = filter.apply(holed);
  EXPECT_FLOAT_EQ(out.at<float>(10, 10), 900.0f);
  EXPECT_EQ(cv::countNonZero(out(region)), 4);
  EXPECT_FLOAT_EQ(out.at<float>(20, 30), 900.0f);
  // The third frame in a row without depth is taken whatever the neighbours.
  out = filter.apply(holed);
  EXPECT_EQ(out.at<float>(10, 10), 0.0f);
  EXPECT_EQ(cv::countNonZero(out(region)), 0);
}

// Depth that comes back is shown once two frames in a row agree with their
// neighbours (one frame late), or, for a lone pixel off its neighbours'
// surface, once three frames in a row agree with each other.
TEST(TemporalDepthFilter, DepthComesBackOneFrameLateALonePixelTwo) {
  cv::Mat holed = plane(900.0f);
  holed.at<float>(10, 10) = 0.0f;
  holed(cv::Rect(30, 20, 8, 8)).setTo(0.0f);
  TemporalDepthFilter filter(TemporalFilterSpec{});
  filter.apply(holed);
  cv::Mat back = plane(900.0f);
  back.at<float>(10, 10) = 930.0f;  // off the plane by more than the slope allows
  cv::Mat out = filter.apply(back);
  EXPECT_EQ(out.at<float>(10, 10), 0.0f);
  EXPECT_EQ(cv::countNonZero(out(cv::Rect(30, 20, 8, 8))), 0);
  out = filter.apply(back);
  EXPECT_EQ(out.at<float>(10, 10), 0.0f);
  EXPECT_EQ(cv::norm(out(cv::Rect(30, 20, 8, 8)), cv::Mat(8, 8, CV_32FC1, cv::Scalar(900.0f)),
                     cv::NORM_INF),
            0.0);
  EXPECT_EQ(filter.apply(back).at<float>(10, 10), 930.0f);
}

// A region that steps to a new depth is shown one frame late, to its edges;
// a lone pixel that jumps and stays (no neighbour sees it) is held back two
// frames: most such jumps are mixed pixels at a silhouette.
TEST(TemporalDepthFilter, ARegionStepsOneFrameLateALoneJumpIsHeldBack) {
  TemporalDepthFilter filter(TemporalFilterSpec{});
  for (int k = 0; k < 5; ++k) {
    filter.apply(plane(1200.0f));
  }
  cv::Mat stepped = plane(1200.0f);
  const cv::Rect region(20, 10, 10, 10);
  stepped(region).setTo(1000.0f);
  stepped.at<float>(40, 50) = 1500.0f;
  const cv::Mat region_after(10, 10, CV_32FC1, cv::Scalar(1000.0f));
  cv::Mat out = filter.apply(stepped);
  EXPECT_EQ(cv::norm(out, plane(1200.0f), cv::NORM_INF), 0.0);
  out = filter.apply(stepped);
  EXPECT_EQ(cv::norm(out(region), region_after, cv::NORM_INF), 0.0);
  EXPECT_FLOAT_EQ(out.at<float>(40, 50), 1200.0f);
  EXPECT_FLOAT_EQ(filter.apply(stepped).at<float>(40, 50), 1500.0f);
}

// A silhouette as the Kinect v2 sees it: a band of pixels between a near and
// a far surface draws a new mixture of the two every frame, or none. Two
// wild values in a row no longer pass as change: the band holds still.
TEST(TemporalDepthFilter, ASilhouettesMixedPixelsHoldStill) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> mix(0.0f, 1.0f);
  const auto frame = [&] {
    cv::Mat z(kH, kW, CV_32FC1);
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        const float near = 1000.0f, far = 2000.0f;
        if (x == 31 || x == 32) {
          const float w = mix(rng);
          z.at<float>(y, x) = w < 0.3f ? 0.0f : std::round(near + mix(rng) * (far - near));
        } else {
          z.at<float>(y, x) = x < 31 ? near : far;
        }
      }
    }
    return z;
  };
  TemporalDepthFilter filter(TemporalFilterSpec{});
  cv::Mat previous = filter.apply(frame());
  const cv::Rect band(31, 0, 2, kH);
  int changed = 0, frames = 0;
  for (int k = 0; k < 30; ++k) {
    const cv::Mat out = filter.apply(frame());
    cv::Mat diff;
    cv::absdiff(out(band), previous(band), diff);
    changed += cv::countNonZero(diff > 0.5f);
    ++frames;
    previous = out;
  }
  // Unfiltered, nearly every band pixel changes every frame.
  const double changed_per_frame = static_cast<double>(changed) / frames;
  EXPECT_LT(changed_per_frame, 0.03 * band.area()) << changed_per_frame << " of " << band.area();
}

TEST(TemporalDepthFilter, DisabledIsACopyAndANewSizeStartsAfresh) {
  TemporalFilterSpec off;
  off.enabled = false;
  TemporalDepthFilter copy(off);
  copy.apply(plane(1000.0f));
  EXPECT_EQ(cv::norm(copy.apply(plane(1001.0f)), plane(1001.0f), cv::NORM_INF), 0.0);

  TemporalDepthFilter filter(TemporalFilterSpec{});
  filter.apply(plane(1000.0f));
  const cv::Mat other(kH / 2, kW / 2, CV_32FC1, cv::Scalar(1001.0f));
  EXPECT_EQ(cv::norm(filter.apply(other), other, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace lenslet

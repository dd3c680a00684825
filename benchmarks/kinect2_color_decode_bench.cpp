// The Kinect v2's colour path on one core: the 1920 x 1080 JPEG decoded
// (with the un-mirroring flip) at each libjpeg-turbo scale the backend can
// pick (kinect2/color_scale.h), and the registration to 512 x 424.

#include <cmath>
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "hal/kinect2/color_jpeg_decoder.h"
#include "pipeline/camera/jpeg_codec.h"
#include "pipeline/kinect2/raw_depth_encoder.h"
#include "pipeline/kinect2/registration.h"

namespace lenslet::kinect2 {
namespace {

// A 1920 x 1080 frame with the entropy of a camera image: smooth shading,
// texture at several scales and seeded sensor noise (sigma 4 levels),
// JPEG quality 90. A real frame's content changes the time by its entropy.
const std::vector<uint8_t>& benchmarkJpeg() {
  static const std::vector<uint8_t> jpeg = [] {
    cv::Mat image(kColorHeight, kColorWidth, CV_8UC3);
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 4.0);
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const double base = 120 + 60 * std::sin(x / 140.0) * std::cos(y / 90.0) +
                            25 * std::sin((x + 2 * y) / 9.0) + 15 * std::sin(x / 2.3);
        cv::Vec3b& p = image.at<cv::Vec3b>(y, x);
        for (int c = 0; c < 3; ++c) {
          p[c] = cv::saturate_cast<uint8_t>(base + 20 * c + noise(rng));
        }
      }
    }
    return encodeJpeg(image, 90).value();
  }();
  return jpeg;
}

void BM_Kinect2ColourDecode(benchmark::State& state) {
  const int eighths = static_cast<int>(state.range(0));
  hal::kinect2::ColorJpegDecoder decoder;
  const std::vector<uint8_t>& jpeg = benchmarkJpeg();
  for (auto _ : state) {
    Result<cv::Mat> image = decoder.decode(jpeg, eighths);
    if (!image) {
      state.SkipWithError(image.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(image->data);
  }
  state.SetItemsProcessed(state.iterations());  // frames
  state.counters["jpeg_kB"] = static_cast<double>(jpeg.size()) / 1000.0;
}
// The argument is the scale in eighths: 8 = full 1920 x 1080.
BENCHMARK(BM_Kinect2ColourDecode)
    ->Arg(8)
    ->Arg(6)
    ->Arg(4)
    ->Arg(3)
    ->Arg(2)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);

// Depth undistortion, colour lookup, z-buffer and occlusion mask of one
// frame (a wall with a box in front), from the colour decoded at k/8.
void BM_Kinect2Registration(benchmark::State& state) {
  const int eighths = static_cast<int>(state.range(0));
  const Registration registration(typicalDepthCameraParams(), typicalColorCameraParams());
  cv::Mat depth(424, 512, CV_32FC1, cv::Scalar(2000.0f));
  depth(cv::Rect(150, 120, 160, 140)).setTo(1400.0f);
  hal::kinect2::ColorJpegDecoder decoder;
  const cv::Mat color = decoder.decode(benchmarkJpeg(), eighths).value();
  cv::Mat undistorted, registered, occluded;
  for (auto _ : state) {
    registration.apply(depth, color, undistorted, registered, &occluded);
    benchmark::DoNotOptimize(registered.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Kinect2Registration)->Arg(8)->Arg(3)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lenslet::kinect2

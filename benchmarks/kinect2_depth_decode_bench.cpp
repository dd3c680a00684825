// One Kinect v2 depth frame decoded on one core (target: 10 ms a frame).

#include <benchmark/benchmark.h>

#include "pipeline/kinect2/depth_decoder.h"
#include "pipeline/kinect2/raw_depth_encoder.h"
#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {
namespace {

// A tilted plane from 800 to 3000 mm with a box in front, moderate amplitude.
std::vector<uint8_t> benchmarkFrame(const DepthCameraParams& params, const P0Tables& p0) {
  cv::Mat depth(kDepthHeight, kDepthWidth, CV_32FC1), amplitude(depth.size(), CV_32FC1);
  for (int y = 0; y < kDepthHeight; ++y) {
    for (int x = 0; x < kDepthWidth; ++x) {
      float z = 800.0f + 2200.0f * float(x) / float(kDepthWidth - 1);
      if (x >= 280 && x < 380 && y >= 150 && y < 260)
        z -= 400.0f;
      depth.at<float>(y, x) = z;
      amplitude.at<float>(y, x) = 1200.0f + 800.0f * float(y) / float(kDepthHeight - 1);
    }
  }
  return encodeRawDepth(depth, amplitude, params, p0);
}

void decodeFrame(benchmark::State& state, bool filters, DecoderLoops loops) {
  if (!decoderLoopsAvailable(loops)) {
    state.SkipWithError("this CPU has no AVX2");
    return;
  }
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(42);
  const std::vector<uint8_t> raw = benchmarkFrame(params, p0);
  DepthDecoderOptions options;
  options.loops = loops;
  options.bilateral_filter = filters;
  options.edge_aware_filter = filters;
  const DepthDecoder decoder(params, p0, options);
  for (auto _ : state) {
    DecodedDepth out = decoder.decode(raw);
    benchmark::DoNotOptimize(out.depth_mm.data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());  // frames
}

// Auto is what the unit runs; the pinned builds give the AVX2 / SSE2 ratio
// in one run.
void BM_Kinect2DepthDecode_FiltersOn(benchmark::State& state) {
  decodeFrame(state, true, DecoderLoops::Auto);
}
void BM_Kinect2DepthDecode_FiltersOff(benchmark::State& state) {
  decodeFrame(state, false, DecoderLoops::Auto);
}
void BM_Kinect2DepthDecode_FiltersOn_Baseline(benchmark::State& state) {
  decodeFrame(state, true, DecoderLoops::Baseline);
}
void BM_Kinect2DepthDecode_FiltersOn_Avx2(benchmark::State& state) {
  decodeFrame(state, true, DecoderLoops::Avx2);
}

BENCHMARK(BM_Kinect2DepthDecode_FiltersOn)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Kinect2DepthDecode_FiltersOff)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Kinect2DepthDecode_FiltersOn_Baseline)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Kinect2DepthDecode_FiltersOn_Avx2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lenslet::kinect2

BENCHMARK_MAIN();

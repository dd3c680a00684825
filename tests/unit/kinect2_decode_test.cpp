#include <gtest/gtest.h>

#include "pipeline/kinect2/device_params.h"
#include "sim/kinect2_usb/raw_depth_encoder.h"

namespace lenslet::kinect2 {
namespace {

TEST(Kinect2DecodeParams, DepthParamsRoundTrip) {
  const DepthCameraParams p = typicalDepthCameraParams();
  auto parsed = parseDepthCameraParams(encodeDepthCameraParams(p));
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(parsed->fx, p.fx);
}

}  // namespace
}  // namespace lenslet::kinect2

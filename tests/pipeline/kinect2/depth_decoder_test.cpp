// Kinect v2 depth decoding: unpacking, companding, the parameter responses,
// the decoder against its inverse model, orientation and registration.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "pipeline/kinect2/depth_decoder.h"
#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/raw_depth_layout.h"
#include "pipeline/kinect2/registration.h"
#include "pipeline/kinect2/raw_depth_encoder.h"

namespace lenslet::kinect2 {
namespace {

// --- 4.4: 11-bit unpacking, stripes and row order -------------------------

TEST(Kinect2DecodeUnpack, SlotsAtStripeAndByteBoundaries) {
  std::vector<uint8_t> row(kDepthRowBytes, 0);
  row[0] = 0xAB;
  row[1] = 0xCD;
  row[2] = 0xEF;
  row[9] = 0xA0;   // slot 7 = bits 77..87: top 3 bits of byte 9 ...
  row[10] = 0x96;  // ... and all of byte 10
  row[11] = 0x34;  // slot 8 starts on a byte: bits 88..98
  row[12] = 0xFA;
  row[176] = 0x5C;  // slot 128 = bit 1408 = byte 176, first sample of stripe 1
  row[177] = 0x03;
  EXPECT_EQ(unpackSlot(row, 0), 0x5AB);                    // 0xAB | (0xCD & 7) << 8
  EXPECT_EQ(unpackSlot(row, 1), 0x5F9);                    // (0xCD >> 3) | (0xEF & 0x3F) << 5
  EXPECT_EQ(unpackSlot(row, 7), (0xA0 >> 5) | 0x96 << 3);  // 0x4B5
  EXPECT_EQ(unpackSlot(row, 8), 0x234);                    // 0x34 | (0xFA & 7) << 8
  EXPECT_EQ(unpackSlot(row, 128), 0x35C);                  // 0x5C | 3 << 8
  // The last slot ends exactly at the end of the row.
  row[702] = 0xE0;
  row[703] = 0xFF;
  EXPECT_EQ(unpackSlot(row, 511), 0x7FF);
}

TEST(Kinect2DecodeUnpack, StripesAndRowOrder) {
  EXPECT_EQ(slotOfColumn(0), 0);
  EXPECT_EQ(slotOfColumn(1), 128);
  EXPECT_EQ(slotOfColumn(3), 384);
  EXPECT_EQ(slotOfColumn(4), 1);
  EXPECT_EQ(slotOfColumn(511), 511);
  EXPECT_EQ(streamRowOfOutputRow(0), 0);
  EXPECT_EQ(streamRowOfOutputRow(211), 211);
  EXPECT_EQ(streamRowOfOutputRow(212), 423);
  EXPECT_EQ(streamRowOfOutputRow(423), 212);
}

// --- 4.5: companding -------------------------------------------------------

TEST(Kinect2DecodeLut, HandComputedCodes) {
  EXPECT_EQ(measurementOfCode(0), 0);
  EXPECT_EQ(measurementOfCode(255), 255);
  EXPECT_EQ(measurementOfCode(256), 256);
  EXPECT_EQ(measurementOfCode(383), 510);  // 256 + 2 * 127
  EXPECT_EQ(measurementOfCode(384), 512);
  EXPECT_EQ(measurementOfCode(896), 8192);
  EXPECT_EQ(measurementOfCode(1023), 16320);  // 8192 + 64 * 127
  EXPECT_EQ(measurementOfCode(1024), kSaturatedMeasurement);
  EXPECT_EQ(measurementOfCode(1025), -1);
  EXPECT_EQ(measurementOfCode(1024 + 640), -2048);
  EXPECT_EQ(measurementOfCode(2047), -16320);
}

TEST(Kinect2DecodeLut, MonotonicMagnitudes) {
  for (uint16_t c = 1; c < 1024; ++c) {
    EXPECT_GT(measurementOfCode(c), measurementOfCode(uint16_t(c - 1))) << c;
    EXPECT_EQ(measurementOfCode(uint16_t(c | 0x400)), -measurementOfCode(c)) << c;
  }
}

// --- 2.5.5-2.5.7: parameter responses --------------------------------------

TEST(Kinect2DecodeParams, DepthParamsRoundTripAndLayout) {
  const DepthCameraParams p = typicalDepthCameraParams();
  const std::vector<uint8_t> bytes = encodeDepthCameraParams(p);
  ASSERT_EQ(bytes.size(), 92u);
  float cx;
  std::memcpy(&cx, bytes.data() + 12, 4);  // offset 8 is the unknown (skew) field
  EXPECT_EQ(cx, p.cx);
  auto parsed = parseDepthCameraParams(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(std::memcmp(&*parsed, &p, sizeof p), 0);
  EXPECT_EQ(encodeDepthCameraParams(*parsed), bytes);
}

TEST(Kinect2DecodeParams, ColorParamsRoundTripAtOddOffsets) {
  const ColorCameraParams p = typicalColorCameraParams();
  const std::vector<uint8_t> bytes = encodeColorCameraParams(p);
  ASSERT_EQ(bytes.size(), 12981u);
  float f, my_x0y0;
  std::memcpy(&f, bytes.data() + 1, 4);
  std::memcpy(&my_x0y0, bytes.data() + 97, 4);
  EXPECT_EQ(f, p.color_f);
  EXPECT_EQ(my_x0y0, p.my[9]);
  auto parsed = parseColorCameraParams(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(std::memcmp(&*parsed, &p, sizeof p), 0);
  EXPECT_EQ(encodeColorCameraParams(*parsed), bytes);
}

TEST(Kinect2DecodeParams, P0TablesRoundTripAndLayout) {
  const P0Tables p0 = syntheticP0Tables(7);
  std::vector<uint8_t> bytes = encodeP0Tables(p0);
  uint16_t first_of_table1;
  std::memcpy(&first_of_table1, bytes.data() + 434214, 2);
  EXPECT_EQ(first_of_table1, p0.table[1][0]);
  bytes.resize(bytes.size() + 100, 0xEE);  // trailing data of unknown length is accepted
  auto parsed = parseP0Tables(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(parsed->table[k], p0.table[k]) << k;
}

TEST(Kinect2DecodeParams, WrongSizesAreErrorsNamingTheResponse) {
  std::vector<uint8_t> short_depth(91), long_color(12982), short_p0(1302571);
  auto depth = parseDepthCameraParams(short_depth);
  ASSERT_FALSE(depth.ok());
  EXPECT_NE(depth.error().message.find("depth camera parameters"), std::string::npos);
  EXPECT_NE(depth.error().message.find("92"), std::string::npos);
  EXPECT_NE(depth.error().message.find("91"), std::string::npos);
  auto color = parseColorCameraParams(long_color);
  ASSERT_FALSE(color.ok());
  EXPECT_NE(color.error().message.find("12982"), std::string::npos);
  auto p0 = parseP0Tables(short_p0);
  ASSERT_FALSE(p0.ok());
  EXPECT_NE(p0.error().message.find("P0"), std::string::npos);
}

// --- Decoder against the encoder (its inverse model) -----------------------

constexpr int kW = kDepthWidth, kH = kDepthHeight;

struct Scene {
  cv::Mat depth, amplitude;
};

// A plane tilted from 800 mm (left) to 3000 mm (right), a box 400 mm in
// front of it, and a moderate amplitude that varies from top to bottom.
Scene planeAndBox() {
  Scene s{cv::Mat(kH, kW, CV_32FC1), cv::Mat(kH, kW, CV_32FC1)};
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      float z = 800.0f + 2200.0f * float(x) / float(kW - 1);
      if (x >= 280 && x < 380 && y >= 150 && y < 260)
        z -= 400.0f;
      s.depth.at<float>(y, x) = z;
      s.amplitude.at<float>(y, x) = 1200.0f + 800.0f * float(y) / float(kH - 1);
    }
  }
  return s;
}

struct Accuracy {
  double valid_fraction;  // of the interior (non-border) pixels
  double max_relative_error;
};

Accuracy compare(const cv::Mat& decoded, const cv::Mat& truth) {
  int valid = 0, interior = 0;
  double worst = 0;
  for (int y = 1; y < kH - 1; ++y) {
    for (int x = 1; x < kW - 1; ++x) {
      ++interior;
      const float d = decoded.at<float>(y, x);
      if (d > 0) {
        ++valid;
        worst =
            std::max(worst, std::abs(double(d) - truth.at<float>(y, x)) / truth.at<float>(y, x));
      }
    }
  }
  return {double(valid) / interior, worst};
}

// Filters off and on, each on both builds of the loops (baseline SSE2 and
// AVX2 + FMA), whichever the CPU would pick.
class Kinect2DecodeRoundTrip : public ::testing::TestWithParam<std::tuple<bool, DecoderLoops>> {};

TEST_P(Kinect2DecodeRoundTrip, DecodedDepthMatchesTheEncodedScene) {
  const bool filters = std::get<0>(GetParam());
  const DecoderLoops loops = std::get<1>(GetParam());
  if (!decoderLoopsAvailable(loops)) {
    GTEST_SKIP() << "this CPU has no AVX2";
  }
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(42);
  const Scene scene = planeAndBox();
  const std::vector<uint8_t> raw = encodeRawDepth(scene.depth, scene.amplitude, params, p0);
  ASSERT_EQ(raw.size(), kRawDepthFrameBytes);

  DepthDecoderOptions options;
  options.loops = loops;
  options.bilateral_filter = filters;
  options.edge_aware_filter = filters;
  const DepthDecoder decoder(params, p0, options);
  EXPECT_EQ(decoder.loops(), loops);
  EXPECT_EQ(decoder.unconvergedPixels(), 0);
  const DecodedDepth out = decoder.decode(raw);
  ASSERT_EQ(out.depth_mm.type(), CV_32FC1);
  ASSERT_EQ(out.depth_mm.rows, kH);
  ASSERT_EQ(out.depth_mm.cols, kW);

  const Accuracy accuracy = compare(out.depth_mm, scene.depth);
  EXPECT_LT(accuracy.max_relative_error, 0.01);
  EXPECT_GE(accuracy.valid_fraction, 0.95);
  for (int y = 0; y < kH; ++y) {
    EXPECT_EQ(out.depth_mm.at<float>(y, 0), 0.0f) << y;
    EXPECT_EQ(out.depth_mm.at<float>(y, kW - 1), 0.0f) << y;
  }
  // IR comes back as the encoded amplitude (to the companding's precision).
  EXPECT_NEAR(out.ir.at<float>(100, 100), scene.amplitude.at<float>(100, 100),
              0.01 * scene.amplitude.at<float>(100, 100));
}

INSTANTIATE_TEST_SUITE_P(Kinect2DecodeFiltersOffAndOn, Kinect2DecodeRoundTrip,
                         ::testing::Combine(::testing::Bool(),
                                            ::testing::Values(DecoderLoops::Baseline,
                                                              DecoderLoops::Avx2)));

// The two builds of the loops differ only by FMA's rounding: the same pixels
// are valid, and depth agrees to a small fraction of a millimetre.
TEST(Kinect2DecodeLoops, BaselineAndAvx2AgreeAndAutoPicksAvx2WhereItCan) {
  if (!decoderLoopsAvailable(DecoderLoops::Avx2)) {
    GTEST_SKIP() << "this CPU has no AVX2";
  }
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(7);
  const Scene scene = planeAndBox();
  const std::vector<uint8_t> raw = encodeRawDepth(scene.depth, scene.amplitude, params, p0);
  DepthDecoderOptions options;
  EXPECT_EQ(DepthDecoder(params, p0, options).loops(), DecoderLoops::Avx2);
  options.loops = DecoderLoops::Baseline;
  const DecodedDepth base = DepthDecoder(params, p0, options).decode(raw);
  options.loops = DecoderLoops::Avx2;
  const DecodedDepth avx2 = DepthDecoder(params, p0, options).decode(raw);
  int both_valid = 0, validity_differs = 0;
  double worst_mm = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const float a = base.depth_mm.at<float>(y, x), b = avx2.depth_mm.at<float>(y, x);
      if ((a > 0) != (b > 0)) {
        ++validity_differs;
      } else if (a > 0) {
        ++both_valid;
        worst_mm = std::max(worst_mm, std::abs(double(a) - b));
      }
    }
  }
  EXPECT_GT(both_valid, kW * kH / 2);
  EXPECT_LE(validity_differs, kW * kH / 10000);  // at most 21 pixels at a threshold
  EXPECT_LT(worst_mm, 0.5);
}

// The IR intrinsics of a real unit (iai_kinect2 calibration), with non-zero
// tangential terms: the undistortion converges everywhere and the round trip
// holds with them too.
TEST(Kinect2DecodeRealCalibration, RoundTripWithARealUnitsIntrinsics) {
  const std::string path =
      std::string(LENSLET_TEST_DATA_DIR) + "/rgbd/kinect2-calib/196605135147/calib_ir.yaml";
  cv::FileStorage file(path, cv::FileStorage::READ);
  if (!file.isOpened())
    GTEST_SKIP() << "no " << path;
  cv::Mat k, dist;
  file["cameraMatrix"] >> k;
  file["distortionCoefficients"] >> dist;
  ASSERT_EQ(k.total(), 9u);
  ASSERT_EQ(dist.total(), 5u);
  DepthCameraParams params{};
  params.fx = float(k.at<double>(0, 0));
  params.fy = float(k.at<double>(1, 1));
  params.cx = float(k.at<double>(0, 2));
  params.cy = float(k.at<double>(1, 2));
  params.k1 = float(dist.at<double>(0));
  params.k2 = float(dist.at<double>(1));
  params.p1 = float(dist.at<double>(2));
  params.p2 = float(dist.at<double>(3));
  params.k3 = float(dist.at<double>(4));
  ASSERT_NE(params.p1, 0.0f);

  const P0Tables p0 = syntheticP0Tables(21);
  const Scene scene = planeAndBox();
  const DepthDecoder decoder(params, p0);
  EXPECT_EQ(decoder.unconvergedPixels(), 0);
  const DecodedDepth out = decoder.decode(encodeRawDepth(scene.depth, scene.amplitude, params, p0));
  const Accuracy accuracy = compare(out.depth_mm, scene.depth);
  EXPECT_LT(accuracy.max_relative_error, 0.01);
  EXPECT_GE(accuracy.valid_fraction, 0.95);
}

// A wall at 2500 mm (amplitude 800) with a box at 1600 mm (amplitude 2000)
// over columns 200..299, and one column of flying pixels at 2050 mm
// (amplitude 1400) at x = 300 between them.
Scene boxWithFlyingPixels() {
  Scene s{cv::Mat(kH, kW, CV_32FC1, cv::Scalar(2500.0f)),
          cv::Mat(kH, kW, CV_32FC1, cv::Scalar(800.0f))};
  s.depth(cv::Rect(200, 100, 100, 200)).setTo(1600.0f);
  s.amplitude(cv::Rect(200, 100, 100, 200)).setTo(2000.0f);
  s.depth(cv::Rect(300, 100, 1, 200)).setTo(2050.0f);
  s.amplitude(cv::Rect(300, 100, 1, 200)).setTo(1400.0f);
  return s;
}

TEST(Kinect2DecodeFilters, BilateralEdgeTestFailsBesideA900MillimetreStep) {
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(3);
  const Scene scene = boxWithFlyingPixels();
  const std::vector<uint8_t> raw = encodeRawDepth(scene.depth, scene.amplitude, params, p0);
  // Left edge of the box (x 199 | 200): group 0's phases differ by
  // 2 pi * 900 / 1875 = 3.02 rad, so delta ~ 1 for each of the three
  // neighbours across the step: D = 3 > 2.5 on both sides of it.
  const DecodedDepth filtered = DepthDecoder(params, p0, {true, true}).decode(raw);
  EXPECT_EQ(filtered.depth_mm.at<float>(200, 199), 0.0f);
  EXPECT_EQ(filtered.depth_mm.at<float>(200, 200), 0.0f);
  EXPECT_NEAR(filtered.depth_mm.at<float>(200, 198), 2500.0f, 25.0f);
  EXPECT_NEAR(filtered.depth_mm.at<float>(200, 201), 1600.0f, 16.0f);
  const DecodedDepth unfiltered = DepthDecoder(params, p0, {false, true}).decode(raw);
  EXPECT_NEAR(unfiltered.depth_mm.at<float>(200, 199), 2500.0f, 25.0f);
  EXPECT_NEAR(unfiltered.depth_mm.at<float>(200, 200), 1600.0f, 16.0f);
}

TEST(Kinect2DecodeFilters, EdgeAwareFilterRejectsFlyingPixels) {
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(4);
  const Scene scene = boxWithFlyingPixels();
  const std::vector<uint8_t> raw = encodeRawDepth(scene.depth, scene.amplitude, params, p0);
  // Bilateral off, so only the edge-aware filter acts: the flying pixel is
  // 450 mm from both its nearest and farthest neighbour and its window's
  // amplitude varies by ~35 % (> 5 %): rejected. Its neighbours are not.
  const DecodedDepth on = DepthDecoder(params, p0, {false, true}).decode(raw);
  EXPECT_EQ(on.depth_mm.at<float>(200, 300), 0.0f);
  EXPECT_NEAR(on.depth_mm.at<float>(200, 299), 1600.0f, 16.0f);
  EXPECT_NEAR(on.depth_mm.at<float>(200, 301), 2500.0f, 25.0f);
  const DecodedDepth off = DepthDecoder(params, p0, {false, false}).decode(raw);
  EXPECT_NEAR(off.depth_mm.at<float>(200, 300), 2050.0f, 20.0f);
}

TEST(Kinect2DecodeFilters, RangeClipOnlyWithTheEdgeFilter) {
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(5);
  Scene scene = planeAndBox();
  scene.depth.setTo(5000.0f);  // beyond max_depth_mm
  const std::vector<uint8_t> raw = encodeRawDepth(scene.depth, scene.amplitude, params, p0);
  const DecodedDepth clipped = DepthDecoder(params, p0).decode(raw);
  EXPECT_EQ(cv::countNonZero(clipped.depth_mm), 0);
  DepthDecoderOptions off;
  off.edge_aware_filter = false;
  const DecodedDepth unclipped = DepthDecoder(params, p0, off).decode(raw);
  EXPECT_NEAR(unclipped.depth_mm.at<float>(200, 200), 5000.0f, 50.0f);
}

// Writes an 11-bit code at storage slot `slot` of stream row `stream_row` of
// sub-image `sub`, bit by bit (independent of the encoder's packing).
void putCode(std::vector<uint8_t>& raw, int sub, int stream_row, int slot, uint16_t code) {
  const std::size_t bit = std::size_t(sub) * kSubImageBytes * 8 +
                          std::size_t(stream_row) * kDepthRowBytes * 8 + 11 * std::size_t(slot);
  for (std::size_t i = 0; i < 11; ++i) {
    const std::size_t b = bit + i;
    const uint8_t mask = uint8_t(1u << (b % 8));
    raw[b / 8] = ((code >> i) & 1) ? uint8_t(raw[b / 8] | mask) : uint8_t(raw[b / 8] & ~mask);
  }
}

TEST(Kinect2DecodeUnpack, OneSampleLandsOnItsUnmirroredPixel) {
  // Code 100 in sub-image 0 at device column 5 (slot 1 + 128 = 129) of
  // stream row 335, which holds output row 635 - 335 = 300. Group 0 then has
  // |(a, b)| = 1.322581 * 100 whatever its P0 offset, so IR =
  // 16 / 3 * 0.6666667 * 132.2581 = 470.25 at output column 511 - 5 = 506.
  std::vector<uint8_t> raw(kRawDepthFrameBytes, 0);
  putCode(raw, 0, 335, 129, 100);
  const DepthDecoder decoder(typicalDepthCameraParams(), syntheticP0Tables(2), {false, false});
  const DecodedDepth out = decoder.decode(raw);
  EXPECT_NEAR(out.ir.at<float>(300, 506), 470.25f, 0.01f);
  EXPECT_EQ(cv::countNonZero(out.ir), 1);
  EXPECT_EQ(cv::countNonZero(out.depth_mm), 0);  // one group alone has no valid phase
}

TEST(Kinect2DecodeFaults, SaturatedSampleGivesFullIrAndNoDepth) {
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(9);
  const Scene scene = planeAndBox();
  std::vector<uint8_t> raw = encodeRawDepth(scene.depth, scene.amplitude, params, p0);
  // Output pixel (y 300, x 100) is device column 411; write code 1024 into
  // sub-image 4 (group 1) at its slot.
  const int y = 300, device_x = kW - 1 - 100;
  putCode(raw, 4, streamRowOfOutputRow(y), slotOfColumn(device_x), 1024);
  DepthDecoderOptions off{false, false};
  const DecodedDepth out = DepthDecoder(params, p0, off).decode(raw);
  EXPECT_EQ(out.ir.at<float>(y, 100), 65535.0f);
  EXPECT_EQ(out.depth_mm.at<float>(y, 100), 0.0f);
  EXPECT_GT(out.depth_mm.at<float>(y, 101), 0.0f);
}

TEST(Kinect2DecodeFaults, WrongFrameSizeThrows) {
  const DepthDecoder decoder(typicalDepthCameraParams(), syntheticP0Tables(1));
  std::vector<uint8_t> raw(kRawDepthFrameBytes - 1);
  EXPECT_THROW((void)decoder.decode(raw), std::invalid_argument);
}

TEST(Kinect2DecodeOrientation, NearerOnTheLeftStaysOnTheLeft) {
  const DepthCameraParams params = typicalDepthCameraParams();
  const P0Tables p0 = syntheticP0Tables(11);
  Scene scene{cv::Mat(kH, kW, CV_32FC1, cv::Scalar(2500.0f)),
              cv::Mat(kH, kW, CV_32FC1, cv::Scalar(1500.0f))};
  scene.depth(cv::Rect(0, 0, kW / 3, kH)).setTo(1000.0f);  // left third near
  const DecodedDepth out =
      DepthDecoder(params, p0).decode(encodeRawDepth(scene.depth, scene.amplitude, params, p0));
  EXPECT_NEAR(out.depth_mm.at<float>(212, 60), 1000.0f, 10.0f);
  EXPECT_NEAR(out.depth_mm.at<float>(212, 450), 2500.0f, 25.0f);
}

// --- 6: registration -----------------------------------------------------

// Every colour pixel has its own colour: B, G = low bytes of column and row,
// R = their high bits.
cv::Mat colourPattern() {
  cv::Mat bgr(kColorHeight, kColorWidth, CV_8UC3);
  for (int v = 0; v < kColorHeight; ++v) {
    for (int u = 0; u < kColorWidth; ++u) {
      bgr.at<cv::Vec3b>(v, u) =
          cv::Vec3b(uint8_t(u & 255), uint8_t(v & 255), uint8_t(((u >> 8) << 4) | (v >> 8)));
    }
  }
  return bgr;
}

// 6.2 in its closed form, for device depth pixel (x, y) at depth z:
// u = P_x / q_c + f_c * shift_m * (1/z - 1/shift_d) + c_cx, v = P_y / q_c + c_cy,
// returned as the un-mirrored colour pixel (column 1919 - round(u)).
cv::Point predictedColourPixel(const DepthCameraParams& d, const ColorCameraParams& c, int x, int y,
                               double z) {
  const double mx = (x - d.cx) * 0.01, my = (y - d.cy) * 0.01;
  const double terms[10] = {mx * mx * mx, my * my * my, mx * mx * my, mx * my * my, mx * mx,
                            my * my,      mx * my,      mx,           my,           1.0};
  double px = 0, py = 0;
  for (int i = 0; i < 10; ++i) {
    px += c.mx[i] * terms[i];
    py += c.my[i] * terms[i];
  }
  const double u =
      px / 0.002199 + double(c.color_f) * c.shift_m * (1.0 / z - 1.0 / c.shift_d) + c.color_cx;
  const double v = py / 0.002199 + c.color_cy;
  return {kColorWidth - 1 - int(std::lround(u)), int(std::lround(v))};
}

TEST(Kinect2DecodeRegistration, FlatWallTakesThePredictedColourPixels) {
  const DepthCameraParams d = typicalDepthCameraParams();
  const ColorCameraParams c = typicalColorCameraParams();
  const Registration registration(d, c);
  const cv::Mat colour = colourPattern();
  const cv::Mat wall(kH, kW, CV_32FC1, cv::Scalar(2000.0f));
  cv::Mat undistorted, registered;
  registration.apply(wall, colour, undistorted, registered);
  ASSERT_EQ(registered.type(), CV_8UC3);
  ASSERT_EQ(registered.size(), wall.size());

  // By hand: device pixel (261, 204) is the principal point, so m_x = m_y = 0:
  // u = 0.02 / 0.002199 + 1081.37 * 52 * (1/2000 - 1/863) + 959.5 = 931.55,
  // v = 0.005 / 0.002199 + 539.5 = 541.77; un-mirrored: output column
  // 511 - 261 = 250, colour column 1919 - 932 = 987, row 542.
  EXPECT_EQ(undistorted.at<float>(204, 250), 2000.0f);
  EXPECT_EQ(registered.at<cv::Vec3b>(204, 250), colour.at<cv::Vec3b>(542, 987));

  const cv::Rect colour_frame(0, 0, kColorWidth, kColorHeight);
  for (const cv::Point device :
       {cv::Point(20, 150), cv::Point(100, 300), cv::Point(480, 250), cv::Point(400, 100)}) {
    const cv::Point expected = predictedColourPixel(d, c, device.x, device.y, 2000.0);
    ASSERT_TRUE(colour_frame.contains(expected)) << device << " -> " << expected;
    const cv::Vec3b got = registered.at<cv::Vec3b>(device.y, kW - 1 - device.x);
    EXPECT_EQ(got, colour.at<cv::Vec3b>(expected)) << device << " -> " << expected;
    EXPECT_EQ(undistorted.at<float>(device.y, kW - 1 - device.x), 2000.0f) << device;
  }
  // The depth camera sees further up and down than the colour camera: the
  // top rows map above the colour frame and stay black.
  const cv::Point above = predictedColourPixel(d, c, 20, 15, 2000.0);
  ASSERT_LT(above.y, 0);
  EXPECT_EQ(registered.at<cv::Vec3b>(15, kW - 1 - 20), cv::Vec3b(0, 0, 0));
}

TEST(Kinect2DecodeRegistration, WallBehindANearBoxIsBlackWhereTheColourCameraCannotSeeIt) {
  const DepthCameraParams d = typicalDepthCameraParams();
  const ColorCameraParams c = typicalColorCameraParams();
  const Registration registration(d, c);
  const cv::Mat colour = colourPattern();
  cv::Mat depth(kH, kW, CV_32FC1, cv::Scalar(2000.0f));
  depth(cv::Rect(250, 150, 50, 100)).setTo(800.0f);
  cv::Mat undistorted, registered;
  registration.apply(depth, colour, undistorted, registered);
  // The colour camera sits beside the depth camera: the box (colour shift
  // +5.1 px at 800 mm) covers the colour pixels of the wall (shift -37.0 px
  // at 2000 mm) up to (5.1 + 37.0) / 2.96 = 14 depth pixels to its left in
  // the un-mirrored image, i.e. output columns ~236..249.
  const cv::Vec3b black(0, 0, 0);
  EXPECT_EQ(registered.at<cv::Vec3b>(200, 240), black);
  EXPECT_EQ(registered.at<cv::Vec3b>(200, 246), black);
  EXPECT_NE(registered.at<cv::Vec3b>(200, 228), black);  // beyond the shadow
  EXPECT_NE(registered.at<cv::Vec3b>(200, 310), black);  // the other side
  // The box itself takes its own predicted colour.
  const int x_out = 275, y = 200;
  const cv::Point expected = predictedColourPixel(d, c, kW - 1 - x_out, y, 800.0);
  EXPECT_EQ(registered.at<cv::Vec3b>(y, x_out), colour.at<cv::Vec3b>(expected));
}

TEST(Kinect2DecodeRegistration, CameraModelIsTheUnmirroredUndistortedDepthCamera) {
  const DepthCameraParams d = typicalDepthCameraParams();
  const CameraModel model = Registration(d, typicalColorCameraParams()).cameraModel();
  EXPECT_EQ(model.depth.width, kW);
  EXPECT_EQ(model.depth.height, kH);
  EXPECT_FLOAT_EQ(float(model.depth.fx), d.fx);
  EXPECT_DOUBLE_EQ(model.depth.cx, 511.0 - double(d.cx));
  EXPECT_FALSE(model.depth.hasDistortion());
  EXPECT_TRUE(model.colorRegisteredToDepth());
}

}  // namespace
}  // namespace lenslet::kinect2

// Full-resolution colour on the live Kinect v2, through the simulated device
// at the USB boundary: the decoded colour and the unit's own colour model
// reach the pipeline, stripes finer than a depth pixel show in the EIA (and
// do not with the colour registered to 512 x 424), and the scaled decode
// picks the factor of kinect2/color_scale.h.

#include <chrono>
#include <cmath>
#include <complex>
#include <optional>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/kinect2/kinect2_camera.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/kinect2/color_model.h"
#include "pipeline/kinect2/color_scale.h"
#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/raw_depth_encoder.h"
#include "pipeline/kinect2/registration.h"
#include "pipeline/render/frame_renderer.h"
#include "sim/kinect2_usb_double/kinect2_usb_double.h"
#include "tests/support/kinect2_usb_content.h"

namespace lenslet {
namespace {

namespace k2 = hal::kinect2;
using sim::kinect2_usb_double::Kinect2UsbDouble;

constexpr int kStripePeriodPx = 5;  // 2 dark and 3 bright colour pixels

// Vertical stripes: 2 dark, 3 bright colour pixels, across the whole image.
cv::Mat stripes() {
  cv::Mat image(1080, 1920, CV_8UC3);
  for (int x = 0; x < image.cols; ++x) {
    image.col(x).setTo(cv::Scalar::all(x % kStripePeriodPx < 2 ? 40 : 220));
  }
  return image;
}

// The test scene (a wall at 2 m, a box at 1.4 m around the view's centre)
// with the stripes as its colour.
sim::kinect2_usb_double::Kinect2Content stripedScene() {
  sim::kinect2_usb_double::Kinect2Content content = test::kinect2TestScene().content;
  cv::Mat mirrored;
  cv::flip(stripes(), mirrored, 1);
  content.jpeg.clear();
  cv::imencode(".jpg", mirrored, content.jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
  return content;
}

k2::Kinect2CameraOptions options(const std::string& scale, double reconstructed) {
  k2::Kinect2CameraOptions o;
  o.device.status_poll_ms = 1;
  o.device.depth_transfers = 4;
  o.device.color_transfers = 4;
  o.camera.stall_timeout_ns = 60 * hal::kNsPerSecond;
  o.color_scale_eighths = scale == "auto" ? 0 : scale[0] - '0';
  o.reconstructed_per_depth_pixel = reconstructed;
  return o;
}

std::optional<RgbdFrame> firstFrame(const k2::Kinect2CameraOptions& o) {
  auto sim = std::make_shared<Kinect2UsbDouble>(stripedScene());
  hal::SteadyClock clock;
  k2::Kinect2Camera camera(clock, sim, o);
  if (!camera.start().ok()) {
    return std::nullopt;
  }
  std::optional<RgbdFrame> frame;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!frame && std::chrono::steady_clock::now() < end) {
    if (std::optional<hal::CameraMessage> m = camera.take()) {
      if (auto* f = std::get_if<RgbdFrame>(&*m)) {
        frame = std::move(*f);
      }
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  camera.stop();
  return frame;
}

// Amplitude, relative to the mean, of the CIIR's horizontal component at
// `period_px`, averaged over the central rows: 2 |DFT| / N / mean.
double stripeContrast(const cv::Mat& ciir_bgr, double period_px) {
  cv::Mat grey;
  cv::cvtColor(ciir_bgr, grey, cv::COLOR_BGR2GRAY);
  const int x0 = grey.cols / 4, n = grey.cols / 2;
  double sum = 0;
  int rows = 0;
  for (int y = grey.rows * 3 / 8; y < grey.rows * 5 / 8; ++y) {
    std::complex<double> acc = 0;
    double mean = 0;
    for (int i = 0; i < n; ++i) {
      const double g = grey.at<uint8_t>(y, x0 + i);
      mean += g;
      acc += g * std::polar(1.0, -2.0 * M_PI * i / period_px);
    }
    mean /= n;
    if (mean > 0) {
      sum += 2.0 * std::abs(acc) / n / mean;
      ++rows;
    }
  }
  return rows ? sum / rows : 0;
}

TEST(HalKinect2FullColour, TheDecodedColourAndTheUnitsModelReachThePipeline) {
  const std::optional<RgbdFrame> frame = firstFrame(options("8/8", 2.0));
  ASSERT_TRUE(frame.has_value());
  ASSERT_EQ(frame->fine_color.size(), cv::Size(1920, 1080));
  ASSERT_NE(frame->fine_color_projection, nullptr);
  ASSERT_EQ(frame->fine_color_occluded.size(), frame->depth_mm.size());
  // The registered 512 x 424 colour stays for everything else.
  EXPECT_EQ(frame->color.size(), frame->depth_mm.size());
  // The model agrees with the registration's own per-pixel mapping (which
  // rounds to the nearest colour pixel) at every depth pixel's centre.
  const kinect2::Registration registration(kinect2::typicalDepthCameraParams(),
                                           kinect2::typicalColorCameraParams());
  const DepthRayTable rays(frame->camera.depth);
  int checked = 0;
  for (int y = 0; y < 424; y += 7) {
    for (int x = 0; x < 512; x += 5) {
      const float z = frame->depth_mm.at<float>(y, x);
      if (!(z > 0)) {
        continue;
      }
      float u_device = 0, v = 0;
      registration.colorPixelOfDevicePixel(511 - x, y, z, u_device, v);
      const std::optional<PixelCoord> p =
          frame->fine_color_projection->colorPixelOf(rays.ray(x, y) * double(z));
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->u, 1919.0 - u_device, 0.01) << x << "," << y;
      EXPECT_NEAR(p->v, v, 0.01) << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 3000);
}

TEST(HalKinect2FullColour, StripesFinerThanADepthPixelShowInTheEia) {
  // 0.5 display mm per camera mm at the box (1.4 m): a depth pixel (3.8 mm)
  // spans 1.9 display mm, 3.2 reconstructed pixels (r = 43 * 0.1796 / (430 / 33)
  // = 0.593 mm); a stripe period (5 colour px, 6.5 mm) spans 3.2 display mm,
  // 18 CIIR pixels of 0.1796 mm, and 1.7 depth pixels.
  const double scale = 0.5;
  const std::optional<RgbdFrame> frame = firstFrame(options("auto", 3.2));
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->fine_color.cols, 1920);  // auto: 8.6 eighths needed, 8/8

  MappingSpec mapping;
  mapping.anchor = AnchorMode::Fixed;
  mapping.fixed_anchor_mm = {0, 0, 1400};
  mapping.scale = ScaleMode::Fixed;
  mapping.fixed_scale = scale;
  static ThreadPool pool(2);
  FrameRenderer renderer(DisplaySpec{}, mapping, MeshSpec{}, RenderSpec{}, pool);
  const DisplayGeometry& d = renderer.display();
  const double period_ciir_px = kStripePeriodPx * 1400.0 /
                                kinect2::typicalColorCameraParams().color_f * scale /
                                d.pixelPitch();

  // Sampled at depth pixels (2.96 colour px apart), the stripes' 0.59 cycles
  // per depth pixel alias to 1 - 0.59 = 0.41: a beat, not the stripes.
  const double depth_px_ciir =
      1400.0 / kinect2::typicalDepthCameraParams().fx * scale / d.pixelPitch();
  const double alias_period_ciir_px = depth_px_ciir / (1.0 - depth_px_ciir / period_ciir_px);

  cv::Mat eia;
  renderer.render(*frame, ModelMethod::Polygon, 43.0, eia);
  cv::Mat ciir = reconstructCiir(eia, d, 43.0, &pool);
  const double full = stripeContrast(ciir, period_ciir_px);
  const double full_alias = stripeContrast(ciir, alias_period_ciir_px);

  RgbdFrame registered = *frame;  // what shading had before: the 512 x 424 colour
  registered.fine_color = cv::Mat();
  registered.fine_color_projection = nullptr;
  renderer.render(registered, ModelMethod::Polygon, 43.0, eia);
  ciir = reconstructCiir(eia, d, 43.0, &pool);
  const double coarse = stripeContrast(ciir, period_ciir_px);
  const double coarse_alias = stripeContrast(ciir, alias_period_ciir_px);

  std::printf(
      "stripes (%.1f CIIR px) / alias (%.1f px): full colour %.3f / %.3f, registered %.3f / "
      "%.3f\n",
      period_ciir_px, alias_period_ciir_px, full, full_alias, coarse, coarse_alias);
  // A square wave of duty 2/5 between 40 and 220 has a fundamental of
  // 2 * 180 sin(0.4 pi) / pi / 148 = 0.74 of its mean; the CIIR's blur of one
  // reconstructed pixel (3.3 of its 18 px period) keeps most of it.
  EXPECT_GT(full, 0.3);
  EXPECT_GT(full, 3 * full_alias);
  // The registered colour shows the beat more than the stripes; what it has
  // at the stripes' frequency is the beat's image through the bilinear
  // interpolation between depth pixels (sinc^2(0.59) = 0.27 of it).
  EXPECT_GT(coarse_alias, coarse);
  EXPECT_GT(full, 3 * coarse);
}

TEST(HalKinect2FullColour, TheScaledDecodePicksTheDerivedFactor) {
  const double per_depth_px =
      kinect2::ColorModel(kinect2::typicalDepthCameraParams(), kinect2::typicalColorCameraParams())
          .colorPixelsPerDepthPixel();
  EXPECT_NEAR(per_depth_px, 2.96, 0.01);  // 0.651 * 0.01 / 0.002199
  // Hand-computed: 8 d / 2.96 eighths, rounded up to 1, 2, 4 or 8.
  EXPECT_EQ(kinect2::colorScaleEighths(1.0, per_depth_px), 4);  // the paper's mapping: 960 x 540
  EXPECT_EQ(kinect2::colorScaleEighths(0.7, per_depth_px), 2);  // 1.9 eighths
  EXPECT_EQ(kinect2::colorScaleEighths(2.0, per_depth_px), 8);  // 5.4 eighths
  EXPECT_EQ(kinect2::colorScaleEighths(0.2, per_depth_px), 1);
  EXPECT_EQ(kinect2::colorScaleEighths(5.0, per_depth_px), 8);  // capped at full resolution
  EXPECT_THROW(kinect2::colorScaleEighths(0.0, per_depth_px), std::invalid_argument);
  for (const double d : {0.7, 1.0}) {
    const std::optional<RgbdFrame> frame = firstFrame(options("auto", d));
    ASSERT_TRUE(frame.has_value());
    const int k = kinect2::colorScaleEighths(d, per_depth_px);
    EXPECT_EQ(frame->fine_color.size(), cv::Size(1920 * k / 8, 1080 * k / 8)) << d;
    // The registered colour comes from the scaled image: still 512 x 424.
    EXPECT_EQ(frame->color.size(), cv::Size(512, 424));
  }
  // An explicit factor wins over auto.
  const std::optional<RgbdFrame> frame = firstFrame(options("2/8", 2.0));
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->fine_color.size(), cv::Size(480, 270));
}

TEST(HalKinect2FullColour, BadColourSettingsNameTheKey) {
  hal::SteadyClock clock;
  for (const auto& [text, expected] :
       {std::pair{"color_scale = \"3/4\"", "camera.kinect2.color_scale"},
        std::pair{"color_scale = 1", "camera.kinect2.color_scale"},
        std::pair{"reconstructed_per_depth_pixel = 0",
                  "camera.kinect2.reconstructed_per_depth_pixel"}}) {
    const toml::table table = toml::parse(text);
    const hal::BackendContext ctx{clock, &table, "lenslet.toml", "camera.kinect2", {}};
    Result<std::unique_ptr<hal::DepthCamera>> made = k2::Kinect2Camera::create(ctx);
    ASSERT_FALSE(made.ok()) << text;
    EXPECT_NE(made.error().message.find(expected), std::string::npos) << made.error().message;
  }
}

}  // namespace
}  // namespace lenslet

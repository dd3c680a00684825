#include "pipeline/eval/image_metrics.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace lenslet {
namespace {

// A deterministic textured BGR test image.
cv::Mat texture(int rows, int cols) {
  cv::Mat img(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      img.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uchar>((r * 7 + c * 3) % 256), static_cast<uchar>((r * c) % 256),
                    static_cast<uchar>(128 + 100 * std::sin(0.3 * c + 0.2 * r)));
    }
  }
  return img;
}

TEST(ImageMetrics, PsnrHandComputed) {
  // b differs from a by exactly 10 in the green channel of every pixel:
  // MSE = (10^2 + 0 + 0) / 3 = 100/3, PSNR = 10 log10(65025 * 3 / 100)
  // = 10 log10(1950.75) = 10 * 3.290202 = 32.90202 dB.
  const cv::Mat a(40, 30, CV_8UC3, cv::Scalar(50, 100, 150));
  const cv::Mat b(40, 30, CV_8UC3, cv::Scalar(50, 110, 150));
  EXPECT_NEAR(psnrDb(a, b), 32.90202, 1e-4);
  EXPECT_NEAR(psnrDb(b, a), 32.90202, 1e-4);
}

TEST(ImageMetrics, PsnrIdenticalIsInfinite) {
  const cv::Mat a = texture(20, 25);
  EXPECT_EQ(psnrDb(a, a.clone()), std::numeric_limits<double>::infinity());
}

TEST(ImageMetrics, SsimIdenticalIsOne) {
  const cv::Mat a = texture(64, 48);
  EXPECT_NEAR(ssimLuma(a, a.clone()), 1.0, 1e-12);
}

TEST(ImageMetrics, SsimOfConstantImagesHandComputed) {
  // Flat images have no variance, so SSIM = (2 mu_x mu_y + C1) / (mu_x^2 + mu_y^2 + C1) with
  // C1 = (0.01 * 255)^2 = 6.5025. Black vs pure blue 100 (BGR order): luma 0.114 * 100 = 11.4,
  // SSIM = 6.5025 / (129.96 + 6.5025) = 0.0476509. Pure red 100: luma 29.9,
  // SSIM = 6.5025 / (894.01 + 6.5025) = 0.00722089. This also checks the channel order.
  const cv::Mat black(32, 32, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat blue(32, 32, CV_8UC3, cv::Scalar(100, 0, 0));
  const cv::Mat red(32, 32, CV_8UC3, cv::Scalar(0, 0, 100));
  EXPECT_NEAR(ssimLuma(black, blue), 0.0476509, 1e-6);
  EXPECT_NEAR(ssimLuma(black, red), 0.00722089, 1e-7);
  // Grey 100 vs grey 110 (luma = the grey level): (22000 + C1) / (22100 + C1) = 0.9954765.
  const cv::Mat g100(16, 16, CV_8UC3, cv::Scalar::all(100));
  const cv::Mat g110(16, 16, CV_8UC3, cv::Scalar::all(110));
  EXPECT_NEAR(ssimLuma(g100, g110), 0.9954765, 1e-6);
}

cv::Mat withNoise(const cv::Mat& img, double sigma) {
  cv::Mat noise(img.size(), CV_16SC3);
  cv::RNG rng(1234);
  rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
  cv::Mat noisy;
  img.convertTo(noisy, CV_16SC3);
  noisy += noise;
  noisy.convertTo(noisy, CV_8UC3);  // saturates
  return noisy;
}

TEST(ImageMetrics, SsimDropsForInvertedAndNoisyImages) {
  const cv::Mat a = texture(64, 64);
  cv::Mat inverted;
  cv::bitwise_not(a, inverted);
  EXPECT_LT(ssimLuma(a, inverted), 0.0);  // anti-correlated structure

  const double mild = ssimLuma(a, withNoise(a, 20));
  const double strong = ssimLuma(a, withNoise(a, 60));
  EXPECT_LT(mild, 0.97);
  EXPECT_LT(strong, mild);
  EXPECT_GT(strong, 0.0);
}

// Direct evaluation of Wang et al.'s formula at every position where the
// 11x11 window fits, with the window built by hand: an independent check of
// the filtering and of the 'valid' region.
double bruteForceSsim(const cv::Mat& a, const cv::Mat& b) {
  const auto luma = [](const cv::Mat& img, int r, int c) {
    const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
    return 0.114 * p[0] + 0.587 * p[1] + 0.299 * p[2];
  };
  double w[11][11];
  double sum = 0;
  for (int i = 0; i < 11; ++i) {
    for (int j = 0; j < 11; ++j) {
      w[i][j] = std::exp(-((i - 5) * (i - 5) + (j - 5) * (j - 5)) / (2 * 1.5 * 1.5));
      sum += w[i][j];
    }
  }
  const double c1 = 6.5025, c2 = 58.5225;  // (0.01 * 255)^2, (0.03 * 255)^2
  double total = 0;
  int count = 0;
  for (int r = 5; r + 5 < a.rows; ++r) {
    for (int c = 5; c + 5 < a.cols; ++c) {
      double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
      for (int i = 0; i < 11; ++i) {
        for (int j = 0; j < 11; ++j) {
          const double k = w[i][j] / sum;
          const double x = luma(a, r + i - 5, c + j - 5);
          const double y = luma(b, r + i - 5, c + j - 5);
          mx += k * x;
          my += k * y;
          sxx += k * x * x;
          syy += k * y * y;
          sxy += k * x * y;
        }
      }
      const double vx = sxx - mx * mx, vy = syy - my * my, cxy = sxy - mx * my;
      total += (2 * mx * my + c1) * (2 * cxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
      ++count;
    }
  }
  return total / count;
}

TEST(ImageMetrics, SsimMatchesDirectEvaluation) {
  const cv::Mat a = texture(23, 31);
  const cv::Mat b = withNoise(a, 30);
  EXPECT_NEAR(ssimLuma(a, b), bruteForceSsim(a, b), 1e-9);
}

TEST(ImageMetrics, SsimIsSymmetric) {
  const cv::Mat a = texture(50, 70);
  cv::Mat b;
  cv::GaussianBlur(a, b, cv::Size(5, 5), 2.0);
  EXPECT_NEAR(ssimLuma(a, b), ssimLuma(b, a), 1e-12);
  EXPECT_LT(ssimLuma(a, b), 1.0);
}

TEST(ImageMetrics, SmallImagesStillWork) {
  const cv::Mat a = texture(5, 7);
  EXPECT_NEAR(ssimLuma(a, a.clone()), 1.0, 1e-12);
}

TEST(ImageMetrics, MismatchedInputsThrow) {
  const cv::Mat a(10, 10, CV_8UC3, cv::Scalar::all(0));
  const cv::Mat wider(10, 11, CV_8UC3, cv::Scalar::all(0));
  const cv::Mat grey(10, 10, CV_8UC1, cv::Scalar::all(0));
  EXPECT_THROW(psnrDb(a, wider), std::invalid_argument);
  EXPECT_THROW(ssimLuma(a, wider), std::invalid_argument);
  EXPECT_THROW(psnrDb(a, grey), std::invalid_argument);
  EXPECT_THROW(ssimLuma(grey, grey), std::invalid_argument);
  EXPECT_THROW(psnrDb(cv::Mat(), cv::Mat()), std::invalid_argument);
}

}  // namespace
}  // namespace lenslet

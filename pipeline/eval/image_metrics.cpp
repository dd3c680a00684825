#include "pipeline/eval/image_metrics.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace lenslet {
namespace {

constexpr int kWindow = 11;
constexpr double kSigma = 1.5;
constexpr double kPeak = 255.0;

void checkPair(const cv::Mat& a, const cv::Mat& b, const char* function) {
  if (a.type() != CV_8UC3 || b.type() != CV_8UC3) {
    throw std::invalid_argument(std::string(function) + ": images must be CV_8UC3");
  }
  if (a.size() != b.size()) {
    throw std::invalid_argument(std::string(function) + ": images differ in size");
  }
  if (a.empty()) {
    throw std::invalid_argument(std::string(function) + ": images are empty");
  }
}

// BT.601 luma in double precision, so that SSIM sees no 8-bit rounding.
cv::Mat luma(const cv::Mat& bgr) {
  cv::Mat as_double;
  bgr.convertTo(as_double, CV_64FC3);
  const cv::Matx13d weights(0.114, 0.587, 0.299);  // B, G, R
  cv::Mat y;
  cv::transform(as_double, y, weights);
  return y;
}

}  // namespace

double psnrDb(const cv::Mat& a, const cv::Mat& b) {
  checkPair(a, b, "psnrDb");
  const double sse = cv::norm(a, b, cv::NORM_L2SQR);
  if (sse == 0.0) {
    return std::numeric_limits<double>::infinity();
  }
  const double mse = sse / (static_cast<double>(a.total()) * a.channels());
  return 10.0 * std::log10(kPeak * kPeak / mse);
}

double ssimLuma(const cv::Mat& a, const cv::Mat& b) {
  checkPair(a, b, "ssimLuma");
  constexpr double kC1 = (0.01 * kPeak) * (0.01 * kPeak);
  constexpr double kC2 = (0.03 * kPeak) * (0.03 * kPeak);

  const cv::Mat x = luma(a);
  const cv::Mat y = luma(b);
  const auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(kWindow, kWindow), kSigma, kSigma, cv::BORDER_REFLECT_101);
    return out;
  };
  const cv::Mat mu_x = blur(x);
  const cv::Mat mu_y = blur(y);
  const cv::Mat mu_xx = mu_x.mul(mu_x);
  const cv::Mat mu_yy = mu_y.mul(mu_y);
  const cv::Mat mu_xy = mu_x.mul(mu_y);
  const cv::Mat var_x = blur(x.mul(x)) - mu_xx;
  const cv::Mat var_y = blur(y.mul(y)) - mu_yy;
  const cv::Mat cov_xy = blur(x.mul(y)) - mu_xy;

  const cv::Mat num = (2.0 * mu_xy + kC1).mul(2.0 * cov_xy + kC2);
  const cv::Mat den = (mu_xx + mu_yy + kC1).mul(var_x + var_y + kC2);
  cv::Mat ssim_map;
  cv::divide(num, den, ssim_map);

  // Interior positions see no border: the same as 'valid' filtering.
  constexpr int kHalf = kWindow / 2;
  if (ssim_map.rows >= kWindow && ssim_map.cols >= kWindow) {
    const cv::Rect valid(kHalf, kHalf, ssim_map.cols - 2 * kHalf, ssim_map.rows - 2 * kHalf);
    return cv::mean(ssim_map(valid))[0];
  }
  return cv::mean(ssim_map)[0];
}

}  // namespace lenslet

#pragma once
// Full-reference image metrics for judging EIAs and their reconstructions
// (docs/spec/optics.md §8).

#include <opencv2/core/mat.hpp>

namespace lenslet {

// PSNR = 10 log10(255^2 / MSE) over all pixels and all three channels of two
// CV_8UC3 images of equal size. +infinity when identical. Throws
// std::invalid_argument on mismatched size/type or empty images (a
// programming error; callers check sizes first).
double psnrDb(const cv::Mat& a, const cv::Mat& b);

// Mean SSIM of the luma (BT.601: 0.299 R + 0.587 G + 0.114 B; images are BGR
// order as OpenCV loads them) with the standard 11x11 Gaussian window sigma
// 1.5, K1 = 0.01, K2 = 0.03, L = 255 (Wang et al. 2004). The mean is over the
// positions where the whole window fits (the reference code's 'valid'
// filtering); an image smaller than the window is filtered with reflected
// borders instead. Luma is not rounded to 8 bits. Same preconditions.
double ssimLuma(const cv::Mat& a, const cv::Mat& b);

}  // namespace lenslet

#include "pipeline/depth/temporal_depth_filter.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace lenslet {

float kinect2AxialNoiseMm(float depth_mm) {
  const float z = depth_mm * 1e-3f;
  return std::max(1.0f, 1.5f - 0.5f * z + 0.3f * z * z);
}

TemporalDepthFilter::TemporalDepthFilter(const TemporalFilterSpec& spec) : spec_(spec) {
  if (!(spec.alpha > 0.0 && spec.alpha <= 1.0) || !(spec.gate_sigmas > 0.0) ||
      !(spec.noise_scale > 0.0)) {
    throw std::invalid_argument("TemporalDepthFilter: alpha in (0, 1], gate and noise scale > 0");
  }
  beta_ = spec.alpha * spec.alpha / (2.0 - spec.alpha);
}

void TemporalDepthFilter::reset() {
  size_ = cv::Size();
  position_.clear();
  velocity_.clear();
}

cv::Mat TemporalDepthFilter::apply(const cv::Mat& depth_mm) {
  if (depth_mm.type() != CV_32FC1) {
    throw std::invalid_argument("TemporalDepthFilter: depth must be CV_32FC1");
  }
  cv::Mat out(depth_mm.size(), CV_32FC1);
  if (!spec_.enabled) {
    depth_mm.copyTo(out);
    return out;
  }
  if (depth_mm.size() != size_) {
    size_ = depth_mm.size();
    position_.assign(static_cast<size_t>(size_.area()), 0.0f);
    velocity_.assign(position_.size(), 0.0f);
    outlier_.assign(position_.size(), 0.0f);
    misses_.assign(position_.size(), 0);
  }
  constexpr float kNoDepth = -1.0f;
  const float alpha = static_cast<float>(spec_.alpha);
  const float beta = static_cast<float>(beta_);
  const float gate = static_cast<float>(spec_.gate_sigmas * spec_.noise_scale);
  size_t jumps = 0;
  for (int y = 0; y < depth_mm.rows; ++y) {
    const float* in = depth_mm.ptr<float>(y);
    float* dst = out.ptr<float>(y);
    const size_t row = static_cast<size_t>(y) * depth_mm.cols;
    float* pos = &position_[row];
    float* vel = &velocity_[row];
    float* pending = &outlier_[row];
    uint8_t* misses = &misses_[row];
    // Whether this frame's outlier confirms the last one as real change: both
    // without depth, the same new depth (a step), or the same motion (a
    // steady move: equal strides in one direction). Flying pixels, whose
    // depth is new every frame, rarely do.
    const auto confirms = [&](int i, float now, bool has) {
      const float before = pending[i];
      if (!has || before <= 0.0f) {
        return !has && before < 0.0f;
      }
      const float noise = gate * kinect2AxialNoiseMm(now);
      const float stride = now - before, last = before - pos[i];
      return std::abs(stride) <= noise ||
             (stride * last > 0.0f &&
              std::abs(stride - last) <= std::max(noise, 0.5f * std::abs(last)));
    };
    for (int x = 0; x < depth_mm.cols; ++x) {
      const float z = in[x];
      const bool valid = z > 0.0f;
      if (pos[x] == 0.0f) {  // no track: start one, or stay empty
        pos[x] = valid ? z : 0.0f;
        vel[x] = 0.0f;
        pending[x] = 0.0f;
        misses[x] = 0;
        jumps += valid ? 1 : 0;
        dst[x] = pos[x];
        continue;
      }
      const float predicted = pos[x] + vel[x];
      const float residual = valid ? z - predicted : 0.0f;
      if (valid && std::abs(residual) <= gate * kinect2AxialNoiseMm(z)) {
        pos[x] = predicted + alpha * residual;
        vel[x] += beta * residual;
        pending[x] = 0.0f;
        misses[x] = 0;
      } else if (pending[x] == 0.0f || (misses[x] < 2 && !confirms(x, z, valid))) {
        // An outlier not (yet) confirmed: keep the track, remember it.
        pos[x] = predicted;
        pending[x] = valid ? z : kNoDepth;
        misses[x] = static_cast<uint8_t>(std::min(misses[x] + 1, 2));
      } else {
        // Confirmed change (or a third outlier in a row): jump to it, moving
        // as the last two outliers moved.
        const float before = pending[x];
        pos[x] = valid ? z : 0.0f;
        vel[x] = valid && before > 0.0f ? z - before : 0.0f;
        pending[x] = 0.0f;
        misses[x] = 0;
        ++jumps;
      }
      dst[x] = pos[x];
    }
  }
  last_resets_ = jumps;
  return out;
}

}  // namespace lenslet

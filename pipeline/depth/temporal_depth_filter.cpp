#include "pipeline/depth/temporal_depth_filter.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace lenslet {

namespace {

constexpr float kNone = 0.0f;
constexpr float kNoDepth = -1.0f;

}  // namespace

float kinect2AxialNoiseMm(float depth_mm) {
  const float z = depth_mm * 1e-3f;
  return std::max(1.0f, 1.5f - 0.5f * z + 0.3f * z * z);
}

TemporalDepthFilter::TemporalDepthFilter(const TemporalFilterSpec& spec) : spec_(spec) {
  if (!(spec.alpha > 0.0 && spec.alpha <= 1.0) || !(spec.gate_sigmas > 0.0) ||
      !(spec.noise_scale > 0.0) || !(spec.neighbour_slope >= 0.0) || spec.min_depth_support < 0 ||
      spec.min_depth_support > 8 || spec.min_hole_support < 0 || spec.min_hole_support > 8) {
    throw std::invalid_argument(
        "TemporalDepthFilter: alpha in (0, 1], gate and noise scale > 0, slope >= 0, supports "
        "in 0 .. 8");
  }
  beta_ = spec.alpha * spec.alpha / (2.0 - spec.alpha);
}

void TemporalDepthFilter::reset() {
  size_ = cv::Size();
  position_.clear();
  velocity_.clear();
  pending_.clear();
  misses_.clear();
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
    // No history: the frame is shown as it is.
    size_ = depth_mm.size();
    const size_t n = static_cast<size_t>(size_.area());
    position_.assign(n, 0.0f);
    velocity_.assign(n, 0.0f);
    pending_.assign(n, Pending{});
    misses_.assign(n, 0);
    for (int y = 0; y < depth_mm.rows; ++y) {
      const float* in = depth_mm.ptr<float>(y);
      float* dst = out.ptr<float>(y);
      for (int x = 0; x < depth_mm.cols; ++x) {
        dst[x] = std::max(in[x], 0.0f);
        position_[static_cast<size_t>(y) * depth_mm.cols + x] = dst[x];
      }
    }
    last_resets_ = n;
    return out;
  }

  const float alpha = static_cast<float>(spec_.alpha);
  const float beta = static_cast<float>(beta_);
  const float gate = static_cast<float>(spec_.gate_sigmas * spec_.noise_scale);
  const float slope = static_cast<float>(spec_.neighbour_slope);
  const int rows = depth_mm.rows, cols = depth_mm.cols;

  // How many of the 8 neighbours measure what pixel (x, y) measures now:
  // a depth within the noise of two readings plus a surface's slope, or no
  // depth.
  const auto support = [&](int x, int y, float now) {
    const float tolerance =
        now > 0.0f ? 1.5f * gate * kinect2AxialNoiseMm(now) + slope * now : 0.0f;
    int count = 0;
    for (int v = std::max(y - 1, 0); v <= std::min(y + 1, rows - 1); ++v) {
      const float* row = depth_mm.ptr<float>(v);
      for (int u = std::max(x - 1, 0); u <= std::min(x + 1, cols - 1); ++u) {
        if (u == x && v == y) {
          continue;
        }
        const float z = row[u];
        count += now > 0.0f ? (z > 0.0f && std::abs(z - now) <= tolerance) : !(z > 0.0f);
      }
    }
    return count;
  };
  const auto coherent = [&](int x, int y, float now) {
    return support(x, y, now) >= (now > 0.0f ? spec_.min_depth_support : spec_.min_hole_support);
  };
  // The same reading twice: no depth twice, or depths within the noise of
  // two readings (their difference has sqrt(2) sigma; the gate is doubled so
  // that a real step is all but never missed).
  const auto same = [&](float before, float now) {
    if (before <= 0.0f || now <= 0.0f) {
      return before == kNoDepth && now == kNoDepth;
    }
    return std::abs(now - before) <= 2.0f * gate * kinect2AxialNoiseMm(now);
  };
  // ... or the next stride of a steady motion: `stride` (now - before) in
  // the direction and about the size of the stride that led to `before`, or
  // of the track's velocity (a moving track that fell behind or ahead).
  const auto sameMotion = [&](float vel, const Pending& before, float now) {
    if (before.depth <= 0.0f || now <= 0.0f) {
      return false;
    }
    const float noise = gate * kinect2AxialNoiseMm(now);
    const auto stridesAgree = [noise](float stride, float last) {
      return stride * last > 0.0f &&
             std::abs(stride - last) <= std::max(noise, 0.5f * std::abs(last));
    };
    const float stride = now - before.depth;
    return stridesAgree(stride, before.stride) ||
           (std::abs(vel) > noise && stridesAgree(stride, vel));
  };

  size_t jumps = 0;
  for (int y = 0; y < rows; ++y) {
    const float* in = depth_mm.ptr<float>(y);
    float* dst = out.ptr<float>(y);
    const size_t row = static_cast<size_t>(y) * cols;
    float* pos = &position_[row];
    float* vel = &velocity_[row];
    Pending* pending = &pending_[row];
    uint8_t* misses = &misses_[row];
    for (int x = 0; x < cols; ++x) {
      const float z = in[x];
      const bool valid = z > 0.0f;
      const float now = valid ? z : kNoDepth;
      Pending& p = pending[x];
      if (pos[x] == 0.0f) {
        // Showing no depth: a depth appears once two frames in a row are
        // coherent, or three in a row agree.
        if (!valid) {
          p = Pending{};
          dst[x] = 0.0f;
          continue;
        }
        const bool is_coherent = coherent(x, y, z);
        const bool agrees = p.depth > 0.0f && same(p.depth, z);
        if ((p.coherent && is_coherent && p.depth > 0.0f) || (agrees && p.agreeing >= 1)) {
          pos[x] = z;
          vel[x] = 0.0f;
          p = Pending{};
          misses[x] = 0;
          ++jumps;
        } else {
          p = Pending{z, 0.0f, static_cast<uint8_t>(agrees ? std::min(p.agreeing + 1, 2) : 0),
                      is_coherent};
        }
        dst[x] = pos[x];
        continue;
      }

      const float predicted = pos[x] + vel[x];
      const float residual = valid ? z - predicted : 0.0f;
      if (valid && std::abs(residual) <= gate * kinect2AxialNoiseMm(z)) {
        pos[x] = predicted + alpha * residual;
        vel[x] += beta * residual;
        p = Pending{};
        misses[x] = 0;
        dst[x] = pos[x];
        continue;
      }
      // An outlier. Confirmed change: it agrees with the last one and its
      // neighbours see it too, or it is the third in a row with one reading.
      const bool agrees = p.depth != kNone && same(p.depth, now);
      const bool moves = p.depth != kNone && sameMotion(vel[x], p, now);
      const bool is_coherent = (agrees || moves) && coherent(x, y, now);
      if (is_coherent || (agrees && p.agreeing >= 1)) {
        // A motion moves on with its last stride. A step's stride is mostly
        // noise: it goes halfway from the track's velocity (so that a still
        // surface does not start to drift, and a slow one is soon followed).
        pos[x] = valid ? z : 0.0f;
        const float stride = z - p.depth;
        vel[x] = !valid ? 0.0f : agrees ? 0.5f * (vel[x] + stride) : stride;
        p = Pending{};
        misses[x] = 0;
        ++jumps;
      } else {
        // Held: coast on the velocity for two frames (a dropout in a steady
        // motion), then stand still until the change is confirmed.
        const float last = p.depth > 0.0f ? p.depth : pos[x];
        if (misses[x] < 2) {
          pos[x] = predicted;
        } else {
          vel[x] = 0.0f;
        }
        p = Pending{now, valid ? z - last : 0.0f,
                    static_cast<uint8_t>(agrees ? std::min(p.agreeing + 1, 2) : 0), false};
        misses[x] = static_cast<uint8_t>(std::min(misses[x] + 1, 2));
      }
      dst[x] = pos[x];
    }
  }
  last_resets_ = jumps;
  return out;
}

}  // namespace lenslet

#include "hal/v4l2/frame_pairer.h"

#include <cstdlib>
#include <stdexcept>
#include <utility>

namespace lenslet::hal::v4l2 {

FramePairer::FramePairer(int64_t tolerance_ns, size_t max_waiting)
    : tolerance_ns_(tolerance_ns), max_waiting_(max_waiting) {
  if (tolerance_ns < 0 || max_waiting == 0) {
    throw std::invalid_argument("FramePairer: tolerance must be >= 0 and max_waiting > 0");
  }
}

void FramePairer::trim(std::deque<CapturedImage>& side, uint64_t& dropped) const {
  while (side.size() > max_waiting_) {
    side.pop_front();
    ++dropped;
  }
}

void FramePairer::addDepth(CapturedImage image) {
  depth_.push_back(std::move(image));
  trim(depth_, counts_.unpaired_depth);
}

void FramePairer::addColor(CapturedImage image) {
  color_.push_back(std::move(image));
  trim(color_, counts_.unpaired_color);
}

std::optional<CapturedPair> FramePairer::next() {
  while (!depth_.empty() && !color_.empty()) {
    const int64_t td = depth_.front().timestamp_ns;
    const int64_t tc = color_.front().timestamp_ns;
    const int64_t gap = std::llabs(tc - td);
    if (tc - td > tolerance_ns_) {
      depth_.pop_front();  // every colour image from now on is later still
      ++counts_.unpaired_depth;
      continue;
    }
    if (td - tc > tolerance_ns_) {
      color_.pop_front();
      ++counts_.unpaired_color;
      continue;
    }
    if (color_.size() > 1 && std::llabs(color_[1].timestamp_ns - td) < gap) {
      color_.pop_front();
      ++counts_.unpaired_color;
      continue;
    }
    if (depth_.size() > 1 && std::llabs(depth_[1].timestamp_ns - tc) < gap) {
      depth_.pop_front();
      ++counts_.unpaired_depth;
      continue;
    }
    CapturedPair pair{std::move(depth_.front()), std::move(color_.front())};
    depth_.pop_front();
    color_.pop_front();
    ++counts_.paired;
    return pair;
  }
  return std::nullopt;
}

void FramePairer::clear() {
  depth_.clear();
  color_.clear();
}

}  // namespace lenslet::hal::v4l2

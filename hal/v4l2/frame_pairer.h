#pragma once
// Pairs depth and colour images from two free-running V4L2 nodes by their
// buffer timestamps.
//
// Rule: the oldest waiting depth image d and the oldest waiting colour image
// c are paired when |t(c) - t(d)| <= tolerance, unless the next waiting image
// on either side is closer to the other one (then the farther one is dropped
// as unpaired). An image that can no longer be paired (the other side has
// already moved past it by more than the tolerance) is dropped and counted.
// Timestamps only grow on each node, so each image is decided as soon as
// the other side has caught up; nothing waits for a better match that has
// not arrived yet. At most `max_waiting` images wait per side (a silent
// other node): the oldest beyond that is dropped and counted.
//
// Threads: one owner (the camera thread).

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>

#include <opencv2/core/mat.hpp>

namespace lenslet::hal::v4l2 {

struct CapturedImage {
  cv::Mat image;
  int64_t timestamp_ns = 0;
  uint32_t sequence = 0;
};

struct CapturedPair {
  CapturedImage depth;
  CapturedImage color;
};

struct PairingCounts {
  uint64_t paired = 0;
  uint64_t unpaired_depth = 0;  // depth images dropped without a colour partner
  uint64_t unpaired_color = 0;  // colour images dropped without a depth partner
};

class FramePairer {
 public:
  // Throws std::invalid_argument for a negative tolerance or max_waiting 0.
  explicit FramePairer(int64_t tolerance_ns, size_t max_waiting = 4);

  void addDepth(CapturedImage image);
  void addColor(CapturedImage image);

  // The next pair that is decided, oldest first; nullopt if none yet.
  std::optional<CapturedPair> next();

  // Forgets the waiting images without counting them (after a reconnect).
  void clear();

  const PairingCounts& counts() const { return counts_; }
  size_t waitingDepth() const { return depth_.size(); }
  size_t waitingColor() const { return color_.size(); }

 private:
  void trim(std::deque<CapturedImage>& side, uint64_t& dropped) const;

  int64_t tolerance_ns_;
  size_t max_waiting_;
  std::deque<CapturedImage> depth_;
  std::deque<CapturedImage> color_;
  PairingCounts counts_;
};

}  // namespace lenslet::hal::v4l2

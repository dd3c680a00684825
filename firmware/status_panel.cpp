#include "firmware/status_panel.h"

#include <algorithm>

namespace lenslet::firmware {
namespace {

constexpr int kMarginPx = 24;
constexpr int kMinStripPx = 160;  // narrower strips cannot hold a readable line

bool sameLines(const StatusLines& a, const StatusLines& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](const StatusLine& x, const StatusLine& y) {
           return x.text == y.text && x.fault == y.fault;
         });
}

}  // namespace

std::optional<cv::Rect> statusArea(cv::Size panel, const cv::Rect& eia) {
  const cv::Rect whole(0, 0, panel.width, panel.height);
  const cv::Rect e = eia & whole;
  const cv::Rect strips[] = {
      {0, 0, e.x, panel.height},                                        // left
      {e.x + e.width, 0, panel.width - e.x - e.width, panel.height},    // right
      {0, 0, panel.width, e.y},                                         // above
      {0, e.y + e.height, panel.width, panel.height - e.y - e.height},  // below
  };
  std::optional<cv::Rect> best;
  for (const cv::Rect& s : strips) {
    const cv::Rect inset(s.x + kMarginPx, s.y + kMarginPx, s.width - 2 * kMarginPx,
                         s.height - 2 * kMarginPx);
    if (inset.width < kMinStripPx || inset.height < kMinStripPx / 2) {
      continue;
    }
    if (!best || inset.area() > best->area()) {
      best = inset;
    }
  }
  return best;
}

void StatusPanel::draw(cv::Mat& panel, const cv::Rect& area, const StatusLines& lines) {
  if (cached_.empty() || cached_.size() != area.size() || !sameLines(lines, cached_lines_)) {
    render(area.size(), lines);
    cached_lines_ = lines;
  }
  cached_.copyTo(panel(area));
}

void StatusPanel::render(const cv::Size& size, const StatusLines& lines) {
  cached_.create(size, CV_8UC3);
  cached_.setTo(cv::Scalar(24, 24, 24));
  if (lines.empty()) {
    return;
  }
  // The font size follows the strip: lines fill at most 60 % of its height,
  // and the longest line fits its width.
  int height = std::clamp(size.height * 6 / 10 / static_cast<int>(lines.size()) * 10 / 16, 12, 64);
  for (; height > 12; --height) {
    int widest = 0;
    for (const StatusLine& line : lines) {
      widest = std::max(widest, text_.measure(line.text, height));
    }
    if (widest <= size.width - 2 * kMarginPx) {
      break;
    }
  }
  const int line_step = height * 16 / 10;
  int baseline = kMarginPx + height;
  for (const StatusLine& line : lines) {
    const cv::Scalar color = line.fault ? cv::Scalar(40, 170, 255) : cv::Scalar(235, 235, 235);
    text_.draw(cached_, kMarginPx, baseline, line.text, height, color);
    baseline += line_step;
  }
}

}  // namespace lenslet::firmware

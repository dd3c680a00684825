#pragma once
// The status panel: the unit's state as lines of text, drawn in the part of
// the panel outside the lens array (an ordinary 2D screen there). The lines
// are a value (StatusLines) so that tests and logs see exactly what the
// panel shows.

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "firmware/text_renderer.h"

namespace lenslet::firmware {

struct StatusLine {
  std::string text;
  bool fault = false;  // drawn in the warning colour
};

using StatusLines = std::vector<StatusLine>;

// Where the status panel goes: the largest free strip beside, above or below
// the EIA rectangle, inset by a margin; nullopt if no strip is usable.
std::optional<cv::Rect> statusArea(cv::Size panel, const cv::Rect& eia);

class StatusPanel {
 public:
  explicit StatusPanel(TextRenderer& text) : text_(text) {}

  // Draws `lines` into `area` of `panel` (background filled). Re-renders
  // only when the lines or the area change; otherwise copies the cached
  // drawing.
  void draw(cv::Mat& panel, const cv::Rect& area, const StatusLines& lines);

 private:
  void render(const cv::Size& size, const StatusLines& lines);

  TextRenderer& text_;
  StatusLines cached_lines_;
  cv::Mat cached_;
};

}  // namespace lenslet::firmware

#pragma once
// Text for the status panel, drawn with FreeType from a real font file
// (DejaVu Sans from Debian's fonts-dejavu-core by default). When the font
// cannot be loaded the renderer falls back to OpenCV's built-in Hershey
// font, so a unit with a broken font package still shows its status.

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include <opencv2/core/mat.hpp>

namespace lenslet::firmware {

constexpr const char* kDefaultFontPath = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

class TextRenderer {
 public:
  // Never throws for a missing or bad font: see usingFallback() and problem().
  explicit TextRenderer(const std::filesystem::path& font = kDefaultFontPath);
  ~TextRenderer();

  TextRenderer(const TextRenderer&) = delete;
  TextRenderer& operator=(const TextRenderer&) = delete;

  bool usingFallback() const { return face_ == nullptr; }
  const std::string& problem() const { return problem_; }

  // Draws UTF-8 `text` with its baseline at (x, baseline_y), `pixel_height`
  // px tall (the em size), blending coverage into the BGR image; clipped to
  // the image. Returns the advance width in px.
  int draw(cv::Mat& bgr, int x, int baseline_y, std::string_view text, int pixel_height,
           const cv::Scalar& color);

  // The advance width the text would take.
  int measure(std::string_view text, int pixel_height);

 private:
  struct FreeType;
  int run(cv::Mat* bgr, int x, int baseline_y, std::string_view text, int pixel_height,
          const cv::Scalar& color);

  std::unique_ptr<FreeType> library_;
  void* face_ = nullptr;  // FT_Face, kept opaque so that users need no FreeType headers
  std::string problem_;
};

}  // namespace lenslet::firmware

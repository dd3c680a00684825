#include "firmware/text_renderer.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cstdint>

#include <opencv2/imgproc.hpp>

namespace lenslet::firmware {

struct TextRenderer::FreeType {
  FT_Library library = nullptr;
  ~FreeType() {
    if (library) {
      FT_Done_FreeType(library);
    }
  }
};

namespace {

FT_Face asFace(void* face) {
  return static_cast<FT_Face>(face);
}

// Decodes one UTF-8 code point; malformed bytes read as U+FFFD.
char32_t nextCodePoint(std::string_view text, size_t& i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i++);
  if (b0 < 0x80) {
    return b0;
  }
  int extra = 0;
  char32_t cp = 0;
  if ((b0 & 0xE0) == 0xC0) {
    extra = 1;
    cp = b0 & 0x1F;
  } else if ((b0 & 0xF0) == 0xE0) {
    extra = 2;
    cp = b0 & 0x0F;
  } else if ((b0 & 0xF8) == 0xF0) {
    extra = 3;
    cp = b0 & 0x07;
  } else {
    return 0xFFFD;
  }
  for (int k = 0; k < extra; ++k) {
    if (i >= text.size() || (byte(i) & 0xC0) != 0x80) {
      return 0xFFFD;
    }
    cp = (cp << 6) | (byte(i++) & 0x3F);
  }
  return cp;
}

void blendGlyph(cv::Mat& bgr, const FT_Bitmap& bitmap, int left, int top, const cv::Scalar& color) {
  for (int row = 0; row < static_cast<int>(bitmap.rows); ++row) {
    const int y = top + row;
    if (y < 0 || y >= bgr.rows) {
      continue;
    }
    const unsigned char* src = bitmap.buffer + row * bitmap.pitch;
    auto* dst = bgr.ptr<cv::Vec3b>(y);
    for (int col = 0; col < static_cast<int>(bitmap.width); ++col) {
      const int x = left + col;
      if (x < 0 || x >= bgr.cols || src[col] == 0) {
        continue;
      }
      const double a = src[col] / 255.0;
      for (int c = 0; c < 3; ++c) {
        dst[x][c] = cv::saturate_cast<uint8_t>(dst[x][c] * (1.0 - a) + color[c] * a);
      }
    }
  }
}

}  // namespace

TextRenderer::TextRenderer(const std::filesystem::path& font) : library_(new FreeType) {
  if (FT_Init_FreeType(&library_->library) != 0) {
    problem_ = "FreeType could not start";
    return;
  }
  FT_Face face = nullptr;
  if (const FT_Error e = FT_New_Face(library_->library, font.c_str(), 0, &face); e != 0) {
    problem_ = "font '" + font.string() + "' could not be loaded (FreeType error " +
               std::to_string(e) + "); using the built-in font";
    return;
  }
  face_ = face;
}

TextRenderer::~TextRenderer() {
  if (face_) {
    FT_Done_Face(asFace(face_));
  }
}

int TextRenderer::draw(cv::Mat& bgr, int x, int baseline_y, std::string_view text, int pixel_height,
                       const cv::Scalar& color) {
  return run(&bgr, x, baseline_y, text, pixel_height, color);
}

int TextRenderer::measure(std::string_view text, int pixel_height) {
  return run(nullptr, 0, 0, text, pixel_height, {});
}

int TextRenderer::run(cv::Mat* bgr, int x, int baseline_y, std::string_view text, int pixel_height,
                      const cv::Scalar& color) {
  if (!face_) {
    const double scale = pixel_height / 30.0;  // Hershey simplex is about 30 px at scale 1
    const int thickness = std::max(1, pixel_height / 12);
    int base = 0;
    const std::string s(text);
    const cv::Size size = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &base);
    if (bgr) {
      cv::putText(*bgr, s, {x, baseline_y}, cv::FONT_HERSHEY_SIMPLEX, scale, color, thickness,
                  cv::LINE_AA);
    }
    return size.width;
  }
  FT_Face face = asFace(face_);
  FT_Set_Pixel_Sizes(face, 0, static_cast<FT_UInt>(std::max(1, pixel_height)));
  int pen = x;
  FT_UInt previous = 0;
  const bool kerning = FT_HAS_KERNING(face);
  for (size_t i = 0; i < text.size();) {
    const char32_t cp = nextCodePoint(text, i);
    const FT_UInt glyph = FT_Get_Char_Index(face, cp);
    if (kerning && previous && glyph) {
      FT_Vector delta{};
      FT_Get_Kerning(face, previous, glyph, FT_KERNING_DEFAULT, &delta);
      pen += static_cast<int>(delta.x >> 6);
    }
    if (FT_Load_Glyph(face, glyph, bgr ? FT_LOAD_RENDER : FT_LOAD_DEFAULT) != 0) {
      continue;
    }
    const FT_GlyphSlot slot = face->glyph;
    if (bgr) {
      blendGlyph(*bgr, slot->bitmap, pen + slot->bitmap_left, baseline_y - slot->bitmap_top, color);
    }
    pen += static_cast<int>(slot->advance.x >> 6);
    previous = glyph;
  }
  return pen - x;
}

}  // namespace lenslet::firmware

#include "pipeline/camera/png_encoder.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include <fmt/format.h>
#include <png.h>
#include <zlib.h>

namespace lenslet {

namespace {

// What the libpng callbacks share. Plain data: it outlives every longjmp.
struct PngSink {
  std::vector<uint8_t>* bytes = nullptr;
  char message[256] = {};  // libpng's error text
};

[[noreturn]] void onError(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngSink*>(png_get_error_ptr(png));
  std::snprintf(sink->message, sizeof sink->message, "%s", message);
  png_longjmp(png, 1);
}

void onWarning(png_structp, png_const_charp) {}

void onWrite(png_structp png, png_bytep data, size_t count) {
  auto* sink = static_cast<PngSink*>(png_get_io_ptr(png));
  sink->bytes->insert(sink->bytes->end(), data, data + count);
}

void onFlush(png_structp) {}

// Holds nothing that needs a destructor, as libpng leaves it by longjmp.
bool writeRows(png_structp png, png_infop info, const cv::Mat& image, png_bytepp rows,
               int compression_level) {
  if (setjmp(png_jmpbuf(png))) {
    return false;
  }
  if (compression_level >= 0) {
    png_set_compression_level(png, compression_level);
    png_set_compression_strategy(png, Z_DEFAULT_STRATEGY);
  } else {
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
    png_set_compression_level(png, Z_BEST_SPEED);
    png_set_compression_strategy(png, Z_RLE);
  }
  const int channels = image.channels();
  const int color_type = channels == 1   ? PNG_COLOR_TYPE_GRAY
                         : channels == 3 ? PNG_COLOR_TYPE_RGB
                                         : PNG_COLOR_TYPE_RGBA;
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.cols),
               static_cast<png_uint_32>(image.rows), image.depth() == CV_8U ? 8 : 16, color_type,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_set_bgr(png);   // OpenCV's channel order
  png_set_swap(png);  // 16-bit samples are little-endian in memory, big-endian in PNG
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

}  // namespace

Result<std::vector<uint8_t>> encodePng(const cv::Mat& image, int compression_level) {
  const int channels = image.channels();
  if (image.empty() || (image.depth() != CV_8U && image.depth() != CV_16U) ||
      (channels != 1 && channels != 3 && channels != 4)) {
    return Error::io(
        fmt::format("a PNG holds 8- or 16-bit images with 1, 3 or 4 channels, not "
                    "this one (depth {}, {} channels, {}x{})",
                    image.depth(), channels, image.cols, image.rows));
  }
  const int level = compression_level < 0 ? kPngFastDefault : std::min(compression_level, 9);
  std::vector<png_bytep> rows(static_cast<size_t>(image.rows));
  for (int r = 0; r < image.rows; ++r) {
    // libpng takes non-const rows but only reads them when writing.
    rows[static_cast<size_t>(r)] = const_cast<png_bytep>(image.ptr<uint8_t>(r));
  }
  std::vector<uint8_t> bytes;
  PngSink sink;
  sink.bytes = &bytes;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, onError, onWarning);
  if (png == nullptr) {
    return Error::internal("libpng cannot start a PNG writer");
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return Error::internal("libpng cannot start a PNG writer");
  }
  png_set_write_fn(png, &sink, onWrite, onFlush);
  const bool ok = writeRows(png, info, image, rows.data(), level);
  png_destroy_write_struct(&png, &info);
  if (!ok) {
    return Error::io(fmt::format("PNG encoding failed: {}", sink.message));
  }
  return bytes;
}

}  // namespace lenslet

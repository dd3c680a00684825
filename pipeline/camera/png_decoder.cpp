#include "pipeline/camera/png_decoder.h"

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <png.h>

namespace lenslet {

namespace {

constexpr size_t kSignatureBytes = 8;
// Deflate, PNG's only compression, expands a byte to at most 1032 bytes (a
// 258-byte match in two bits), so the pixel data a file can hold is bounded
// by its size.
constexpr uint64_t kMaxInflateRatio = 1032;
// OpenCV's own limit for a decoded image (CV_IO_MAX_IMAGE_PIXELS).
constexpr uint64_t kMaxPixels = uint64_t{1} << 30;

// What the libpng callbacks share. Plain data: it outlives every longjmp.
struct PngSource {
  const uint8_t* data = nullptr;
  size_t size = 0;
  size_t position = 0;
  bool truncated = false;
  char message[256] = {};  // libpng's error text
};

// The header, as the file declares it.
struct PngHeader {
  png_uint_32 width = 0;
  png_uint_32 height = 0;
  int bit_depth = 0;
  int color_type = 0;
  int file_channels = 0;
};

[[noreturn]] void onError(png_structp png, png_const_charp message) {
  auto* source = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(source->message, sizeof source->message, "%s", message);
  png_longjmp(png, 1);
}

// Warnings (an unknown sRGB profile, a bad ancillary CRC) do not stop the
// decoding; libpng's default would print them.
void onWarning(png_structp, png_const_charp) {}

void onRead(png_structp png, png_bytep out, size_t count) {
  auto* source = static_cast<PngSource*>(png_get_io_ptr(png));
  if (count > source->size - source->position) {
    source->truncated = true;
    png_error(png, "the file ends early");
  }
  std::memcpy(out, source->data + source->position, count);
  source->position += count;
}

// The two functions with setjmp hold nothing that needs a destructor, as
// libpng leaves them by longjmp on an error.

// Reads the header and sets up the transforms to OpenCV's IMREAD_UNCHANGED
// layout; false on an error.
bool readHeader(png_structp png, png_infop info, PngHeader* header) {
  if (setjmp(png_jmpbuf(png))) {
    return false;
  }
  png_read_info(png, info);
  header->width = png_get_image_width(png, info);
  header->height = png_get_image_height(png, info);
  header->bit_depth = png_get_bit_depth(png, info);
  header->color_type = png_get_color_type(png, info);
  header->file_channels = png_get_channels(png, info);
  const int color_type = header->color_type;
  if (color_type == PNG_COLOR_TYPE_PALETTE) {
    png_set_palette_to_rgb(png);
  }
  if (color_type == PNG_COLOR_TYPE_GRAY && header->bit_depth < 8) {
    png_set_expand_gray_1_2_4_to_8(png);
  }
  if ((color_type & PNG_COLOR_MASK_COLOR) != 0 && png_get_valid(png, info, PNG_INFO_tRNS) != 0) {
    png_set_tRNS_to_alpha(png);
  }
  if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA) {
    png_set_gray_to_rgb(png);
  }
  if (color_type != PNG_COLOR_TYPE_GRAY) {
    png_set_bgr(png);
  }
  if (header->bit_depth == 16) {
    png_set_swap(png);  // to the host's little-endian order
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return true;
}

bool readRows(png_structp png, png_infop info, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) {
    return false;
  }
  png_read_image(png, rows);
  png_read_end(png, info);
  return true;
}

struct PngReadStruct {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngReadStruct() { png_destroy_read_struct(&png, info != nullptr ? &info : nullptr, nullptr); }
};

Error failure(const PngSource& source) {
  if (source.truncated) {
    return Error::io("truncated PNG (the file ends before the image does)");
  }
  return Error::io(fmt::format("damaged PNG: {}", source.message));
}

}  // namespace

bool isPng(std::span<const uint8_t> bytes) {
  return bytes.size() >= kSignatureBytes && png_sig_cmp(bytes.data(), 0, kSignatureBytes) == 0;
}

Result<cv::Mat> decodePng(std::span<const uint8_t> bytes) {
  if (!isPng(bytes)) {
    return Error::io("not a PNG (no PNG signature)");
  }
  PngSource source;
  source.data = bytes.data();
  source.size = bytes.size();
  PngReadStruct read;
  read.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &source, onError, onWarning);
  if (read.png == nullptr) {
    return Error::io("libpng cannot start");
  }
  read.info = png_create_info_struct(read.png);
  if (read.info == nullptr) {
    return Error::io("libpng cannot start");
  }
  png_set_read_fn(read.png, &source, onRead);

  PngHeader header;
  if (!readHeader(read.png, read.info, &header)) {
    return failure(source);
  }
  // The sizes the header declares, checked before anything is allocated.
  const uint64_t width = header.width, height = header.height;
  const uint64_t file_row_bytes =
      (width * static_cast<uint64_t>(header.file_channels * header.bit_depth) + 7) / 8;
  if (width * height > kMaxPixels) {
    return Error::io(fmt::format("PNG of {}x{} pixels, more than the {} that images may have",
                                 width, height, kMaxPixels));
  }
  if (height * file_row_bytes > kMaxInflateRatio * bytes.size()) {
    return Error::io(fmt::format(
        "damaged PNG: a {}x{} image needs {} bytes of pixel data, more than its {} bytes can hold",
        width, height, height * file_row_bytes, bytes.size()));
  }
  const int channels = png_get_channels(read.png, read.info);
  const int depth = png_get_bit_depth(read.png, read.info);
  if ((channels != 1 && channels != 3 && channels != 4) || (depth != 8 && depth != 16)) {
    return Error::io(fmt::format("PNG decodes to {} channel(s) of {} bits, not a layout we read",
                                 channels, depth));
  }
  cv::Mat image(static_cast<int>(height), static_cast<int>(width),
                CV_MAKETYPE(depth == 16 ? CV_16U : CV_8U, channels));
  if (png_get_rowbytes(read.png, read.info) != image.cols * image.elemSize()) {
    return Error::io("PNG rows are not the size expected");
  }
  std::vector<png_bytep> rows(static_cast<size_t>(image.rows));
  for (int y = 0; y < image.rows; ++y) {
    rows[static_cast<size_t>(y)] = image.ptr<png_byte>(y);
  }
  if (!readRows(read.png, read.info, rows.data())) {
    return failure(source);
  }
  return image;
}

}  // namespace lenslet

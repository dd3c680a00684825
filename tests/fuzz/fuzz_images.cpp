// The image decoders of our own from arbitrary bytes: PNGs (the input starts
// with the PNG signature) through pipeline/camera/png_decoder.h, anything
// else as a JPEG through the header check of pipeline/camera/frame_io.h, the
// JPEG decoder of image files and MJPG frames (pipeline/camera/jpeg_codec.h)
// and the Kinect v2's colour decoder (hal/kinect2/color_jpeg_decoder.h).
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/kinect2/color_jpeg_decoder.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/camera/jpeg_codec.h"
#include "pipeline/camera/png_decoder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  if (lenslet::isPng(bytes)) {
    (void)lenslet::decodePng(bytes).ok();
    return 0;
  }
  (void)lenslet::jpegHeaderSize(bytes);
  (void)lenslet::decodeJpeg(bytes, lenslet::JpegPixels::AsStored).ok();
  static lenslet::hal::kinect2::ColorJpegDecoder decoder;
  (void)decoder.decode(bytes).ok();
  return 0;
}

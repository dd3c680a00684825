#pragma once
// Sizes of the Kinect v2 raw depth stream (docs/spec/kinect2-usb.md §4.1, 4.4): ten
// 11-bit packed sub-images of 512 x 424 samples, each followed on the wire by
// a 152-byte footer.

#include <cstddef>

namespace lenslet::kinect2 {

inline constexpr int kDepthWidth = 512;
inline constexpr int kDepthHeight = 424;
inline constexpr std::size_t kDepthRowBytes = 704;  // 512 samples x 11 bits
inline constexpr std::size_t kSubImageBytes = kDepthRowBytes * kDepthHeight;  // 298 496
inline constexpr int kSubImagesPerFrame = 10;
inline constexpr std::size_t kRawDepthFrameBytes = kSubImagesPerFrame * kSubImageBytes;
inline constexpr std::size_t kDepthFooterBytes = 152;

static_assert(kSubImageBytes == 298496);

}  // namespace lenslet::kinect2

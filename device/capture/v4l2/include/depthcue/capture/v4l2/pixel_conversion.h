// depthcue: conversions from the raw V4L2 pixel formats to the 8-bit RGB that the
// pipeline consumes (target depthcue_capture_v4l2).
//
// YUYV is taken as BT.601 with limited ("studio") range, Y in [16, 235] and U, V in
// [16, 240], which is what UVC cameras deliver. Fixed-point, exactly:
//   C = Y - 16, D = U - 128, E = V - 128
//   R = clamp((298 C + 409 E + 128) >> 8)
//   G = clamp((298 C - 100 D - 208 E + 128) >> 8)
//   B = clamp((298 C + 516 D + 128) >> 8)          clamp to [0, 255]
// (within 1 of the real-valued BT.601 inverse for every input). GREY is replicated.
//
// Thread-safety: reentrant.
#pragma once

#include <cstdint>

#include "depthcue/image.h"

namespace depthcue::capture::v4l2 {

/// One YUYV sample triple to RGB by the formula above.
struct Rgb8 {
  std::uint8_t r, g, b;
};
Rgb8 yuv601_to_rgb(std::uint8_t y, std::uint8_t u, std::uint8_t v);

/// `yuyv`: width pixels of 2 channels (Y0 U0 Y1 V0 ... as the bytes come), width
/// even. `rgb` is resized to width x height x 3 (no allocation once large enough).
void yuyv_to_rgb(ImageView<const std::uint8_t> yuyv, ImageU8* rgb);
/// 1 channel -> 3 equal channels.
void grey_to_rgb(ImageView<const std::uint8_t> grey, ImageU8* rgb);

}  // namespace depthcue::capture::v4l2

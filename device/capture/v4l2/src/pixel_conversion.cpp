#include "depthcue/capture/v4l2/pixel_conversion.h"

namespace depthcue::capture::v4l2 {
namespace {

inline std::uint8_t clamp_shift(int v) {
  if (v <= 0) return 0;
  v >>= 8;
  return static_cast<std::uint8_t>(v > 255 ? 255 : v);
}

}  // namespace

Rgb8 yuv601_to_rgb(std::uint8_t y, std::uint8_t u, std::uint8_t v) {
  const int c = static_cast<int>(y) - 16, d = static_cast<int>(u) - 128, e = static_cast<int>(v) - 128;
  return {clamp_shift(298 * c + 409 * e + 128), clamp_shift(298 * c - 100 * d - 208 * e + 128),
          clamp_shift(298 * c + 516 * d + 128)};
}

void yuyv_to_rgb(ImageView<const std::uint8_t> yuyv, ImageU8* rgb) {
  rgb->resize(yuyv.width, yuyv.height, 3);
  for (int y = 0; y < yuyv.height; ++y) {
    const std::uint8_t* s = yuyv.row(y);
    std::uint8_t* d = rgb->row(y);
    for (int x = 0; x + 1 < yuyv.width; x += 2, s += 4, d += 6) {
      const Rgb8 a = yuv601_to_rgb(s[0], s[1], s[3]);
      const Rgb8 b = yuv601_to_rgb(s[2], s[1], s[3]);
      d[0] = a.r; d[1] = a.g; d[2] = a.b;
      d[3] = b.r; d[4] = b.g; d[5] = b.b;
    }
  }
}

void grey_to_rgb(ImageView<const std::uint8_t> grey, ImageU8* rgb) {
  rgb->resize(grey.width, grey.height, 3);
  for (int y = 0; y < grey.height; ++y) {
    const std::uint8_t* s = grey.row(y);
    std::uint8_t* d = rgb->row(y);
    for (int x = 0; x < grey.width; ++x, d += 3) d[0] = d[1] = d[2] = s[x];
  }
}

}  // namespace depthcue::capture::v4l2

// Test helpers: real images in the camera's pixel formats (what a fake camera
// serves) and the exact comparisons of what the backend delivers.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "depthcue/capture/aravis/config.h"
#include "depthcue/image.h"

namespace depthcue::capture::testing_util {

/// The grey value a Mono8 camera serves for an RGB pixel.
inline std::uint8_t grey(const std::uint8_t* p) {
  return static_cast<std::uint8_t>((77 * p[0] + 150 * p[1] + 29 * p[2] + 128) >> 8);
}

/// The colour channel (0 R, 1 G, 2 B) a GenICam Bayer mosaic samples at (x, y):
/// the name gives the top-left 2x2 row by row (RG = R G / G B).
inline int bayer_channel(AravisPixelFormat f, int x, int y) {
  const char* p = f == AravisPixelFormat::kBayerRg8   ? "RGGB"
                  : f == AravisPixelFormat::kBayerGr8 ? "GRBG"
                  : f == AravisPixelFormat::kBayerGb8 ? "GBRG"
                                                      : "BGGR";
  const char c = p[(y % 2) * 2 + (x % 2)];
  return c == 'R' ? 0 : (c == 'G' ? 1 : 2);
}

/// One view in the camera's format: w * h * (1 or 3) bytes, rows packed.
inline std::vector<std::uint8_t> encode(const ImageU8& rgb, AravisPixelFormat f) {
  const int w = rgb.width(), h = rgb.height();
  const int bpp = f == AravisPixelFormat::kRgb8 ? 3 : 1;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * bpp);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* s = rgb.row(y);
    std::uint8_t* d = out.data() + static_cast<std::size_t>(y) * w * bpp;
    for (int x = 0; x < w; ++x) {
      if (f == AravisPixelFormat::kRgb8) {
        std::memcpy(d + 3 * x, s + 3 * x, 3);
      } else if (f == AravisPixelFormat::kMono8) {
        d[x] = grey(s + 3 * x);
      } else {
        d[x] = s[3 * x + bayer_channel(f, x, y)];
      }
    }
  }
  return out;
}

/// A side-by-side frame (left | right) in the camera's format.
inline std::vector<std::uint8_t> side_by_side(const ImageU8& l, const ImageU8& r, AravisPixelFormat f) {
  const auto a = encode(l, f), b = encode(r, f);
  const int bpp = f == AravisPixelFormat::kRgb8 ? 3 : 1;
  const std::size_t row = static_cast<std::size_t>(l.width()) * bpp;
  std::vector<std::uint8_t> out(a.size() + b.size());
  for (int y = 0; y < l.height(); ++y) {
    std::memcpy(out.data() + 2 * row * y, a.data() + row * y, row);
    std::memcpy(out.data() + 2 * row * y + row, b.data() + row * y, row);
  }
  return out;
}

/// What a Mono8 camera's view becomes: its grey in R, G and B.
inline ImageU8 grey_rgb(const ImageU8& rgb) {
  ImageU8 out(rgb.width(), rgb.height(), 3);
  for (int y = 0; y < rgb.height(); ++y)
    for (int x = 0; x < rgb.width(); ++x) {
      const std::uint8_t g = grey(rgb.row(y) + 3 * x);
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = g;
    }
  return out;
}

/// Same size, same channels, every byte equal.
inline bool equal(const ImageU8& a, const ImageU8& b) {
  if (a.width() != b.width() || a.height() != b.height() || a.channels() != b.channels()) return false;
  for (int y = 0; y < a.height(); ++y)
    if (std::memcmp(a.row(y), b.row(y), static_cast<std::size_t>(a.width()) * a.channels()) != 0) return false;
  return true;
}

}  // namespace depthcue::capture::testing_util

// Shared helpers of the stereo tests: synthetic stereo pairs with a known
// disparity field, and comparisons that report the first difference.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/stereo/stereo_image.h"

namespace depthcue::stereo::test {

/// A textured pair: the right view is the left view shifted by a known disparity
/// (`near` inside a central rectangle, `far` elsewhere), plus a little noise, so
/// the scene has an occluding foreground, its stereo shadow and texture
/// everywhere. Values 0..255 (times `scale` for 16-bit tests).
struct SyntheticPair {
  ImageU8 left, right;  // 1 channel
  ImageF truth;         // left-view disparity, px
};

inline SyntheticPair make_pair(int w, int h, int far, int near, std::uint32_t seed, int noise = 2) {
  SyntheticPair p;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> tex(0, 255), nz(-noise, noise);
  // Texture wider than the image so the shift never samples outside it.
  const int pad = 600;
  std::vector<std::uint8_t> bg(static_cast<std::size_t>(w + pad) * h), fg(static_cast<std::size_t>(w + pad) * h);
  // Blocky texture (2x2 cells) so the census sees structure, not only noise.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w + pad; ++x) {
      if ((x % 2 == 0) && (y % 2 == 0)) {
        bg[static_cast<std::size_t>(y) * (w + pad) + x] = static_cast<std::uint8_t>(tex(rng));
        fg[static_cast<std::size_t>(y) * (w + pad) + x] = static_cast<std::uint8_t>(tex(rng));
      } else {
        const int sx = x - (x % 2), sy = y - (y % 2);
        bg[static_cast<std::size_t>(y) * (w + pad) + x] = bg[static_cast<std::size_t>(sy) * (w + pad) + sx];
        fg[static_cast<std::size_t>(y) * (w + pad) + x] = fg[static_cast<std::size_t>(sy) * (w + pad) + sx];
      }
    }
  const int x0 = w / 3, x1 = 2 * w / 3, y0 = h / 4, y1 = 3 * h / 4;
  auto in_fg = [&](int x, int y) { return x >= x0 && x < x1 && y >= y0 && y < y1; };
  p.left.resize(w, h, 1);
  p.right.resize(w, h, 1);
  p.truth.resize(w, h, 1);
  auto clamp8 = [](int v) { return static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v)); };
  const int off = pad / 2;  // texture coordinate of image x = 0 in the left view
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool f = in_fg(x, y);
      const auto& t = f ? fg : bg;
      p.left.at(x, y) = clamp8(t[static_cast<std::size_t>(y) * (w + pad) + x + off] + nz(rng));
      p.truth.at(x, y) = static_cast<float>(f ? near : far);
    }
  // Right view: right pixel xr shows the left point x = xr + d: the foreground if
  // it lands there, else the background.
  for (int y = 0; y < h; ++y)
    for (int xr = 0; xr < w; ++xr) {
      const int xf = xr + near;
      const bool f = in_fg(xf, y);
      const int xs = f ? xf : xr + far;
      const auto& t = f ? fg : bg;
      p.right.at(xr, y) = clamp8(t[static_cast<std::size_t>(y) * (w + pad) + xs + off] + nz(rng));
    }
  return p;
}

/// "first difference at (x, y[, k]): a vs b; n differences" or "".
template <typename T, typename U>
std::string first_difference(const T* a, const U* b, std::size_t n, int width, int per_pixel = 1) {
  std::size_t count = 0, first = n;
  for (std::size_t i = 0; i < n; ++i)
    if (!(a[i] == b[i])) {
      if (first == n) first = i;
      ++count;
    }
  if (count == 0) return "";
  const std::size_t pix = first / per_pixel;
  std::ostringstream s;
  s << "first difference at (" << pix % width << ", " << pix / width;
  if (per_pixel > 1) s << ", k " << first % per_pixel;
  s << "): " << +a[first] << " vs " << +b[first] << "; " << count << " of " << n << " differ";
  return s.str();
}

}  // namespace depthcue::stereo::test

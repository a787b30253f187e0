// Shared helpers of the core tests: synthetic images with known content.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "depthcue/cpu_reference.h"
#include "depthcue/image.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue::test {

/// Random Lab planes (L in [0,100], a, b in [-60, 60]), fixed seed.
inline cpu::LabPlanes random_lab(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> L(0.0f, 100.0f), ab(-60.0f, 60.0f);
  cpu::LabPlanes lab;
  lab.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      lab.L.at(x, y) = L(rng);
      lab.a.at(x, y) = ab(rng);
      lab.b.at(x, y) = ab(rng);
    }
  return lab;
}

/// Lab planes filled by f(x, y) -> px::Lab.
template <typename F>
cpu::LabPlanes lab_from(int w, int h, F f) {
  cpu::LabPlanes lab;
  lab.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const px::Lab c = f(x, y);
      lab.L.at(x, y) = c.L;
      lab.a.at(x, y) = c.a;
      lab.b.at(x, y) = c.b;
    }
  return lab;
}

template <typename F>
ImageF plane_from(int w, int h, F f) {
  ImageF img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at(x, y) = f(x, y);
  return img;
}

/// 8-bit RGB test pattern with texture, edges and colour (deterministic).
inline ImageU8 pattern_rgb(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-20, 20);
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int cx = (x / 16 + y / 16) % 2;
      img.at(x, y, 0) = static_cast<std::uint8_t>(std::clamp(40 + 150 * cx + noise(rng), 0, 255));
      img.at(x, y, 1) = static_cast<std::uint8_t>(std::clamp((x * 255) / std::max(1, w - 1) + noise(rng), 0, 255));
      img.at(x, y, 2) = static_cast<std::uint8_t>(std::clamp((y * 255) / std::max(1, h - 1) + noise(rng), 0, 255));
    }
  return img;
}

}  // namespace depthcue::test

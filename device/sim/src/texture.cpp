#include "texture.h"

#include <stdexcept>

namespace depthcue::sim::detail {

Texture::Texture(int w, int h, float texels_per_m) : tpm_(texels_per_m) {
  if (w < 1 || h < 1 || (w & (w - 1)) != 0 || (h & (h - 1)) != 0)
    throw std::logic_error("texture size must be a power of two");
  MipLevel l0;
  l0.width = w;
  l0.height = h;
  while ((1 << l0.shift) < w) ++l0.shift;
  l0.px.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0xff000000u);
  levels_.push_back(std::move(l0));
}

void Texture::build_mips() {
  levels_.resize(1);
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const MipLevel& src = levels_.back();
    MipLevel dst;
    dst.width = src.width > 1 ? src.width / 2 : 1;
    dst.height = src.height > 1 ? src.height / 2 : 1;
    while ((1 << dst.shift) < dst.width) ++dst.shift;
    dst.px.resize(static_cast<std::size_t>(dst.width) * static_cast<std::size_t>(dst.height));
    for (int y = 0; y < dst.height; ++y) {
      const int y0 = (2 * y) % src.height, y1 = (2 * y + 1) % src.height;
      for (int x = 0; x < dst.width; ++x) {
        const int x0 = (2 * x) % src.width, x1 = (2 * x + 1) % src.width;
        const std::uint32_t p[4] = {src.px[static_cast<std::size_t>(y0) * src.width + x0],
                                    src.px[static_cast<std::size_t>(y0) * src.width + x1],
                                    src.px[static_cast<std::size_t>(y1) * src.width + x0],
                                    src.px[static_cast<std::size_t>(y1) * src.width + x1]};
        std::uint32_t out = 0;
        for (int c = 0; c < 4; ++c) {
          std::uint32_t sum = 2;  // rounding
          for (std::uint32_t q : p) sum += (q >> (8 * c)) & 255u;
          out |= (sum / 4u) << (8 * c);
        }
        dst.px[static_cast<std::size_t>(y) * dst.width + x] = out;
      }
    }
    levels_.push_back(std::move(dst));
  }
}

namespace {
inline int wrap(int i, int period) {
  if (static_cast<unsigned>(i) < static_cast<unsigned>(period)) return i;
  const int m = i % period;
  return m < 0 ? m + period : m;
}
inline int floor_int(float v) {
  const int i = static_cast<int>(v);
  return static_cast<float>(i) > v ? i - 1 : i;
}
}  // namespace

float tile_value_noise(float x, float y, int period, std::uint32_t seed) {
  const float fx = x * static_cast<float>(period), fy = y * static_cast<float>(period);
  const int ix = floor_int(fx), iy = floor_int(fy);
  const float tx = fx - static_cast<float>(ix), ty = fy - static_cast<float>(iy);
  const int x0 = wrap(ix, period), y0 = wrap(iy, period);
  const int x1 = x0 + 1 == period ? 0 : x0 + 1, y1 = y0 + 1 == period ? 0 : y0 + 1;
  // Lattice values in [-1, 1): one hash per row, one per lattice point.
  const std::uint32_t h0 = hash_u32(static_cast<std::uint32_t>(y0) + seed * 0x9e3779b9U);
  const std::uint32_t h1 = hash_u32(static_cast<std::uint32_t>(y1) + seed * 0x9e3779b9U);
  auto v = [](std::uint32_t row, int a) {
    return unit_float(hash_u32(row ^ (static_cast<std::uint32_t>(a) * 0x27d4eb2dU))) * 2.0f - 1.0f;
  };
  const float v00 = v(h0, x0), v10 = v(h0, x1), v01 = v(h1, x0), v11 = v(h1, x1);
  const float sx = tx * tx * (3.0f - 2.0f * tx), sy = ty * ty * (3.0f - 2.0f * ty);
  const float a = v00 + (v10 - v00) * sx;
  const float b = v01 + (v11 - v01) * sx;
  return a + (b - a) * sy;
}

float tile_fbm(float x, float y, int period, int octaves, std::uint32_t seed) {
  float sum = 0.0f, amp = 0.5f, norm = 0.0f;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * tile_value_noise(x, y, period << o, seed + 977u * static_cast<std::uint32_t>(o));
    norm += amp;
    amp *= 0.5f;
  }
  return sum / norm;
}

}  // namespace depthcue::sim::detail

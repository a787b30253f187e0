// depthcue sim: tileable RGBA8 textures with a mip chain and integer (SWAR) bilinear /
// trilinear sampling. Integer arithmetic only in the sampler: deterministic on every
// machine, and cheap (one 32-bit lerp blends all four channels).
//
// Texel layout 0xAABBGGRR; level 0 is w x h (powers of two); coordinates are in level-0
// texels and wrap (the textures tile seamlessly).
#pragma once

#include <cstdint>
#include <vector>

#include "det_math.h"

namespace depthcue::sim::detail {

inline std::uint32_t pack_rgb(int r, int g, int b) {
  return static_cast<std::uint32_t>(clampi(r, 0, 255)) | (static_cast<std::uint32_t>(clampi(g, 0, 255)) << 8) |
         (static_cast<std::uint32_t>(clampi(b, 0, 255)) << 16) | 0xff000000u;
}
inline int red(std::uint32_t p) { return static_cast<int>(p & 255u); }
inline int green(std::uint32_t p) { return static_cast<int>((p >> 8) & 255u); }
inline int blue(std::uint32_t p) { return static_cast<int>((p >> 16) & 255u); }

/// a + (b - a) * w / 256 per channel, w in [0, 256], rounded.
inline std::uint32_t lerp_rgba(std::uint32_t a, std::uint32_t b, std::uint32_t w) {
  const std::uint32_t iw = 256u - w;
  const std::uint32_t rb = (((a & 0x00ff00ffu) * iw + (b & 0x00ff00ffu) * w + 0x00800080u) >> 8) & 0x00ff00ffu;
  const std::uint32_t ag = (((a >> 8) & 0x00ff00ffu) * iw + ((b >> 8) & 0x00ff00ffu) * w + 0x00800080u) & 0xff00ff00u;
  return rb | ag;
}

struct MipLevel {
  int width = 0;
  int height = 0;
  int shift = 0;                 ///< log2(width)
  std::vector<std::uint32_t> px; ///< width * height texels
};

class Texture {
 public:
  Texture() = default;
  /// w, h: powers of two >= 1. texels_per_m: the scale at which materials map it.
  Texture(int w, int h, float texels_per_m);

  std::uint32_t* data() { return levels_[0].px.data(); }
  std::uint32_t& at(int x, int y) { return levels_[0].px[static_cast<std::size_t>(y) * levels_[0].width + x]; }
  int width() const { return levels_[0].width; }
  int height() const { return levels_[0].height; }
  float texels_per_m() const { return tpm_; }
  int levels() const { return static_cast<int>(levels_.size()); }
  /// Builds the mip chain from level 0 (2x2 box filter, wrap-around).
  void build_mips();

  /// One mip level, ready for sampling.
  struct LevelRef {
    const std::uint32_t* px = nullptr;
    unsigned mask_x = 0, mask_y = 0;
    int shift = 0;
    float scale = 1.0f;  ///< level texels per level-0 texel
  };
  /// The level(s) and blend chosen once for a run of pixels (see sampler()).
  struct Sampler {
    LevelRef a, b;            ///< level l and l + 1
    std::uint32_t blend = 0;  ///< [0, 256]: weight of b; 0 = a alone
  };
  LevelRef level(int l) const {
    const MipLevel& L = levels_[static_cast<std::size_t>(l)];
    LevelRef r;
    r.px = L.px.data();
    r.mask_x = static_cast<unsigned>(L.width - 1);
    r.mask_y = static_cast<unsigned>(L.height - 1);
    r.shift = L.shift;
    r.scale = 1.0f / static_cast<float>(1 << l);
    return r;
  }
  /// lod = log2(footprint in level-0 texels): trilinear between the two nearest
  /// levels.
  Sampler sampler(float lod) const {
    Sampler r;
    const int last = levels() - 1;
    if (!(lod > 0.0f)) {
      r.a = level(0);
      return r;
    }
    if (lod >= static_cast<float>(last)) {
      r.a = level(last);
      return r;
    }
    const int l = static_cast<int>(lod);
    const std::uint32_t blend = static_cast<std::uint32_t>((lod - static_cast<float>(l)) * 256.0f);
    r.a = level(l);
    if (blend != 0u) r.b = level(l + 1);
    r.blend = blend;
    return r;
  }

  /// Bilinear sample of one level at level-0 texel coordinates (s, t) (wrapping).
  static std::uint32_t bilinear(const LevelRef& L, float s, float t) {
    const float fs = clampf(s * L.scale - 0.5f, -4.0e6f, 4.0e6f);
    const float ft = clampf(t * L.scale - 0.5f, -4.0e6f, 4.0e6f);
    // floor() by truncation and correction (exact here: |fs| < 2^22): cheaper than
    // the SSE2 floor sequence, the same result on every machine.
    int xi = static_cast<int>(fs), yi = static_cast<int>(ft);
    xi -= static_cast<float>(xi) > fs ? 1 : 0;
    yi -= static_cast<float>(yi) > ft ? 1 : 0;
    const std::uint32_t wx = static_cast<std::uint32_t>((fs - static_cast<float>(xi)) * 256.0f);
    const std::uint32_t wy = static_cast<std::uint32_t>((ft - static_cast<float>(yi)) * 256.0f);
    const unsigned x0 = static_cast<unsigned>(xi) & L.mask_x, x1 = (x0 + 1u) & L.mask_x;
    const unsigned y0 = static_cast<unsigned>(yi) & L.mask_y, y1 = (y0 + 1u) & L.mask_y;
    const std::uint32_t* r0 = L.px + (static_cast<std::size_t>(y0) << L.shift);
    const std::uint32_t* r1 = L.px + (static_cast<std::size_t>(y1) << L.shift);
    return lerp_rgba(lerp_rgba(r0[x0], r0[x1], wx), lerp_rgba(r1[x0], r1[x1], wx), wy);
  }
  static std::uint32_t sample(const Sampler& sm, float s, float t) {
    const std::uint32_t a = bilinear(sm.a, s, t);
    if (sm.blend == 0u) return a;
    return lerp_rgba(a, bilinear(sm.b, s, t), sm.blend);
  }

 private:
  std::vector<MipLevel> levels_;
  float tpm_ = 1.0f;
};

// --- tileable value noise for texture generation (float, deterministic) ------
/// Value noise with `period` lattice cells across the tile; (x, y) in [0, 1) of the tile.
float tile_value_noise(float x, float y, int period, std::uint32_t seed);
/// Sum of `octaves` value-noise octaves, base period `period`, gain 0.5: about [-1, 1].
float tile_fbm(float x, float y, int period, int octaves, std::uint32_t seed);

}  // namespace depthcue::sim::detail

// depthcue sim: the procedural textures of the street (generated once per seed).
//
// Each generator writes level 0 of a tileable texture from integer hashes and
// tileable value noise (float, +-*/ only: deterministic), then builds its mip chain.
// Colours are albedos in 8-bit sRGB-like units; the renderer multiplies them by the
// light. Every texture carries fine grain at the 1-4 texel scale on top of its
// pattern so that no surface but the sky is flat enough to defeat stereo matching.
#include "street_textures.h"

#include <cmath>

#include "det_math.h"

namespace depthcue::sim::detail {
namespace {

/// Signed grain in [-1, 1) from a texel hash.
inline float grain(int x, int y, std::uint32_t seed) {
  return unit_float(hash3(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), seed)) * 2.0f - 1.0f;
}

template <class F>
Texture generate(int w, int h, float tpm, F&& texel) {
  Texture t(w, h, tpm);
  std::uint32_t* px = t.data();
#ifdef _OPENMP
#pragma omp parallel for schedule(static)
#endif
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) px[static_cast<std::size_t>(y) * w + x] = texel(x, y);
  t.build_mips();
  return t;
}

Texture asphalt(std::uint32_t s) {
  const int n = 1024;
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float patches = tile_fbm(u, v, 4, 3, s + 1);     // ~1 m: repairs, wear
    const float mid = tile_fbm(u, v, 48, 3, s + 2);        // ~8 cm: mottling
    float g = 84.0f + 22.0f * patches + 16.0f * mid + 20.0f * grain(x, y, s + 3);
    // Aggregate: bright and dark stones of 2x2 texels (8 mm).
    const float st = unit_float(hash3(static_cast<std::uint32_t>(x >> 1), static_cast<std::uint32_t>(y >> 1), s + 4));
    if (st < 0.05f) g += 45.0f + 600.0f * st;
    else if (st > 0.96f) g -= 30.0f;
    // Darker tar seams where the patch noise crosses a level.
    const float seam = std::fabs(patches - 0.1f);
    if (seam < 0.01f) g -= 16.0f;
    const int gi = static_cast<int>(g);
    return pack_rgb(gi, gi, gi + 3);
  });
}

Texture paving(std::uint32_t s) {
  const int n = 512;  // 2 m: 4 x 4 slabs of 0.5 m
  return generate(n, n, 256.0f, [=](int x, int y) {
    const int slab_x = x / 128, slab_y = y / 128;
    const int lx = x % 128, ly = y % 128;
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float tone = unit_float(hash3(static_cast<std::uint32_t>(slab_x), static_cast<std::uint32_t>(slab_y), s + 10));
    float g = 146.0f + 34.0f * tone + 12.0f * tile_fbm(u, v, 16, 4, s + 11) + 18.0f * grain(x, y, s + 12);
    const float chip = unit_float(hash3(static_cast<std::uint32_t>(x >> 1), static_cast<std::uint32_t>(y >> 1), s + 13));
    if (chip < 0.03f) g -= 40.0f;
    if (lx < 3 || ly < 3) g = 72.0f + 14.0f * grain(x, y, s + 14);          // joints
    else if (lx < 5 || ly < 5) g -= 18.0f;                                    // worn edge
    const int gi = static_cast<int>(g);
    return pack_rgb(gi + 4, gi + 1, gi - 3);
  });
}

Texture kerb(std::uint32_t s) {
  const int n = 256;  // 1 m of granite kerb stone, one joint
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    float g = 150.0f + 10.0f * tile_fbm(u, v, 8, 3, s + 20) + 34.0f * grain(x, y, s + 21);
    const float mica = unit_float(hash3(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), s + 22));
    if (mica < 0.06f) g = 55.0f;
    if (x < 3) g = 60.0f;
    const int gi = static_cast<int>(g);
    return pack_rgb(gi, gi, gi + 2);
  });
}

Texture grass(std::uint32_t s) {
  const int n = 512;  // 4 m
  return generate(n, n, 128.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float patch = tile_fbm(u, v, 6, 3, s + 30);
    const float blades = grain(x, y, s + 31) * 0.6f + 0.4f * tile_value_noise(u, v, 256, s + 32);
    const float dry = clampf(patch * 2.0f - 0.3f, 0.0f, 1.0f);
    const float tufts = tile_fbm(u, v, 48, 3, s + 33);
    const float r = 62.0f + 40.0f * dry + 26.0f * blades + 14.0f * tufts;
    const float gg = 104.0f + 6.0f * dry + 38.0f * blades + 10.0f * patch + 24.0f * tufts;
    const float b = 38.0f + 8.0f * dry + 14.0f * blades;
    return pack_rgb(static_cast<int>(r), static_cast<int>(gg), static_cast<int>(b));
  });
}

Texture plaster(std::uint32_t s) {
  const int n = 512;  // 2 m of rough render
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float stain = tile_fbm(u * 1.0f, v, 3, 3, s + 40);
    // Roughcast: energy at every scale from 1 texel (4 mm) to 0.25 m.
    float g = 200.0f + 10.0f * tile_fbm(u, v, 8, 3, s + 41) + 18.0f * tile_fbm(u, v, 48, 3, s + 42) +
              11.0f * grain(x, y, s + 43);
    if (stain > 0.25f) g -= 40.0f * (stain - 0.25f);
    const int gi = static_cast<int>(g);
    return pack_rgb(gi, gi, gi);
  });
}

Texture brick(std::uint32_t s, bool red) {
  const int n = 512;  // 2 m: 8 bricks of 0.25 m per course, 24 courses of 83.3 mm
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float sm = static_cast<float>(x) / 256.0f, tm = static_cast<float>(y) / 256.0f;  // metres
    const float course_h = 2.0f / 24.0f;
    const int course = static_cast<int>(tm / course_h);
    const float shift = (course & 1) ? 0.125f : 0.0f;
    float bs = sm + shift;
    if (bs >= 2.0f) bs -= 2.0f;
    const int bi = static_cast<int>(bs / 0.25f);
    const float ls = bs - static_cast<float>(bi) * 0.25f, lt = tm - static_cast<float>(course) * course_h;
    const bool mortar = ls < 0.010f || lt < 0.010f;
    const float g = grain(x, y, s + 50);
    if (mortar) {
      const int m = static_cast<int>(172.0f + 14.0f * g);
      return pack_rgb(m, m - 3, m - 10);
    }
    const std::uint32_t hb = hash3(static_cast<std::uint32_t>(bi), static_cast<std::uint32_t>(course), s + 51);
    const float tone = 0.82f + 0.3f * unit_float(hb);
    const bool dark = (hb & 15u) == 0u;
    const float edge = (ls < 0.018f || lt < 0.018f) ? 0.9f : 1.0f;
    const float f = tone * edge * (dark ? 0.7f : 1.0f) *
                    (1.0f + 0.06f * tile_fbm(static_cast<float>(x) / n, static_cast<float>(y) / n, 64, 2, s + 52)) +
                    0.07f * g;
    if (red) return pack_rgb(static_cast<int>(168.0f * f), static_cast<int>(78.0f * f), static_cast<int>(58.0f * f));
    return pack_rgb(static_cast<int>(208.0f * f), static_cast<int>(176.0f * f), static_cast<int>(118.0f * f));
  });
}

Texture stone(std::uint32_t s) {
  const int n = 256;  // 1 m of sandstone blocks (plinths, cornices)
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    float g = 1.0f + 0.07f * tile_fbm(u, v, 8, 4, s + 60) + 0.1f * tile_fbm(u, v, 32, 3, s + 62) +
              0.09f * grain(x, y, s + 61);
    if ((x % 128) < 2) g *= 0.6f;  // block joints every 0.5 m
    return pack_rgb(static_cast<int>(168.0f * g), static_cast<int>(158.0f * g), static_cast<int>(140.0f * g));
  });
}

/// A window over its whole opening: (u, v) in [0, 1], v = 0 at the bottom (the sill).
Texture window(std::uint32_t s, int style) {
  const int n = 256;
  return generate(n, n, 1.0f, [=](int x, int y) {
    const float u = (static_cast<float>(x) + 0.5f) / n, v = (static_cast<float>(y) + 0.5f) / n;
    const float g = grain(x, y, s + 70 + static_cast<std::uint32_t>(style));
    const bool dark_frame = style == 2;
    const int fr = dark_frame ? 92 : 232, fg = dark_frame ? 64 : 230, fb = dark_frame ? 44 : 224;
    // Sill (bottom 7 %), projecting stone.
    if (v < 0.07f) {
      const float k = v < 0.02f ? 0.55f : 1.0f;  // shadow under the sill's front edge
      const int c = static_cast<int>((196.0f + 10.0f * g) * k);
      return pack_rgb(c, c - 4, c - 12);
    }
    const float vf = (v - 0.07f) / 0.93f;  // frame space
    const float fw = 0.075f;               // frame width (fraction)
    if (u < fw || u > 1.0f - fw || vf < fw || vf > 1.0f - fw) {
      const float k = (u < 0.02f || vf > 0.98f) ? 0.7f : 1.0f;
      return pack_rgb(static_cast<int>((fr + 8.0f * g) * k), static_cast<int>((fg + 8.0f * g) * k),
                      static_cast<int>((fb + 8.0f * g) * k));
    }
    // Mullions.
    const float iu = (u - fw) / (1.0f - 2.0f * fw), iv = (vf - fw) / (1.0f - 2.0f * fw);
    const float mw = 0.028f;
    bool mullion = false;
    if (style == 0) mullion = std::fabs(iu - 0.5f) < mw || std::fabs(iv - 0.62f) < mw;
    if (style == 1) mullion = std::fabs(iu - 0.5f) < mw || std::fabs(iv - 0.34f) < mw || std::fabs(iv - 0.67f) < mw ||
                              std::fabs(iu - 0.25f) < mw * 0.7f || std::fabs(iu - 0.75f) < mw * 0.7f;
    if (style == 2) mullion = std::fabs(iu - 0.5f) < mw;
    if (mullion) return pack_rgb(fr - 12 + static_cast<int>(8.0f * g), fg - 12, fb - 12);
    // Reveal shadow along the top and the left of the opening (the frame sits back).
    const float shade = (iv > 0.93f || iu < 0.05f) ? 0.6f : 1.0f;
    // Curtains (style 2) and blinds (style 3).
    if (style == 2 && (iu < 0.2f || iu > 0.8f)) {
      const float fold = std::fabs(std::fmod(iu * 22.0f, 2.0f) - 1.0f);
      const float c = (150.0f + 55.0f * fold + 10.0f * g) * shade;
      return pack_rgb(static_cast<int>(c), static_cast<int>(c * 0.86f), static_cast<int>(c * 0.72f));
    }
    if (style == 3 && iv > 0.55f) {
      const float slat = std::fmod(iv * 40.0f, 1.0f) < 0.2f ? 0.75f : 1.0f;
      const float c = (205.0f + 8.0f * g) * slat * shade;
      return pack_rgb(static_cast<int>(c), static_cast<int>(c), static_cast<int>(c * 0.95f));
    }
    // Glass: a dark interior with a reflection of the sky and the street opposite.
    const float refl = tile_fbm(u * 0.7f, v * 0.3f + 0.1f * static_cast<float>(style), 3, 4, s + 80);
    const float sky = clampf(iv * 1.2f - 0.25f, 0.0f, 1.0f);
    const float sheen = std::fabs(iu - iv * 0.6f - 0.15f) < 0.08f ? 22.0f : 0.0f;
    const float base = (34.0f + 60.0f * sky + 40.0f * clampf(refl + 0.2f, 0.0f, 1.0f) + sheen + 6.0f * g) * shade;
    return pack_rgb(static_cast<int>(base * 0.85f), static_cast<int>(base * 0.97f), static_cast<int>(base * 1.12f + 6.0f));
  });
}

/// A door over its opening: (u, v) in [0, 1], v = 0 at the threshold.
Texture door(std::uint32_t s, int style) {
  const int w = 128, h = 256;
  return generate(w, h, 1.0f, [=](int x, int y) {
    const float u = (static_cast<float>(x) + 0.5f) / w, v = (static_cast<float>(y) + 0.5f) / h;
    const float g = grain(x, y, s + 90 + static_cast<std::uint32_t>(style));
    const float grain_wood = tile_fbm(u * 0.25f, v * 2.0f, 2, 4, s + 91);
    float k = 1.0f + 0.2f * grain_wood + 0.07f * tile_fbm(u, v, 16, 3, s + 92) + 0.06f * g;
    const float fw = 0.08f;
    if (u < fw || u > 1.0f - fw || v > 1.0f - fw * 0.5f) k *= 0.8f;  // frame
    else {
      // Panels: 2 columns x 2 rows, a glazed top light in style 1.
      const float pu = (u - fw) / (1.0f - 2.0f * fw), pv = v / (1.0f - fw * 0.5f);
      if (style == 1 && pv > 0.72f && pv < 0.95f && pu > 0.1f && pu < 0.9f) {
        const float c = 50.0f + 50.0f * pv + 6.0f * g;
        return pack_rgb(static_cast<int>(c * 0.85f), static_cast<int>(c * 0.95f), static_cast<int>(c * 1.1f));
      }
      const float cu = std::fmod(pu * 2.0f, 1.0f), cv = std::fmod(pv * 2.0f, 1.0f);
      if (cu > 0.15f && cu < 0.85f && cv > 0.12f && cv < 0.88f) {
        if (cu < 0.2f || cv > 0.83f) k *= 0.72f;        // panel shadow edge
        else if (cu > 0.8f || cv < 0.17f) k *= 1.15f;   // lit edge
        else k *= 0.93f;
      }
      if (std::fabs(u - 0.84f) < 0.03f && std::fabs(v - 0.47f) < 0.02f)
        return pack_rgb(205, 170, 80);  // handle
    }
    // Neutral painted wood (the façade's door tint colours it).
    const float c = 150.0f * k;
    return pack_rgb(static_cast<int>(c), static_cast<int>(c * 0.96f), static_cast<int>(c * 0.9f));
  });
}

Texture hedge(std::uint32_t s) {
  const int n = 512;  // 4 m
  return generate(n, n, 128.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float leaves = tile_fbm(u, v, 64, 3, s + 100);
    const float clumps = tile_fbm(u, v, 8, 3, s + 101);
    float k = 0.75f + 0.9f * leaves + 0.35f * clumps + 0.25f * grain(x, y, s + 102);
    if (leaves < -0.35f) k *= 0.35f;  // holes into the dark interior
    k = clampf(k, 0.1f, 1.6f);
    return pack_rgb(static_cast<int>(38.0f * k), static_cast<int>(78.0f * k), static_cast<int>(34.0f * k));
  });
}

Texture cardboard(std::uint32_t s) {
  const int n = 256;  // 1 m
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float fibre = tile_fbm(u, v, 4, 2, s + 110) * 0.5f + tile_value_noise(u, v * 16.0f, 8, s + 111) * 0.5f;
    float k = 1.0f + 0.16f * fibre + 0.1f * tile_fbm(u, v, 24, 3, s + 114) + 0.07f * grain(x, y, s + 112);
    const float print = tile_fbm(u, v, 5, 3, s + 113);
    if (print > 0.5f) k *= 0.7f;  // printed marks and dirt
    return pack_rgb(static_cast<int>(168.0f * k), static_cast<int>(126.0f * k), static_cast<int>(84.0f * k));
  });
}

Texture crate(std::uint32_t s) {
  const int n = 256;  // 1 m, planks of 0.125 m along s
  return generate(n, n, 256.0f, [=](int x, int y) {
    const int plank = y / 32, ly = y % 32;
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    if (ly < 3) return pack_rgb(40, 28, 18);  // gaps
    const float tone = 0.85f + 0.3f * unit_float(hash3(static_cast<std::uint32_t>(plank), 7u, s + 120));
    const float woodg = tile_fbm(u * 0.5f, v * 8.0f, 2, 4, s + 121);
    const float k = tone * (1.0f + 0.18f * woodg + 0.06f * grain(x, y, s + 122)) * (ly < 6 ? 0.85f : 1.0f);
    return pack_rgb(static_cast<int>(170.0f * k), static_cast<int>(124.0f * k), static_cast<int>(78.0f * k));
  });
}

Texture plastic(std::uint32_t s) {
  const int n = 256;  // 1 m: moulded ribs every 0.125 m
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const int rib = x % 32;
    float k = 1.0f + 0.06f * tile_fbm(u, v, 16, 3, s + 130) + 0.07f * grain(x, y, s + 131);
    if (rib < 3) k *= 1.25f;
    else if (rib < 6) k *= 0.8f;
    const float scuff = tile_fbm(u, v, 12, 3, s + 132);
    if (scuff > 0.35f) k *= 1.2f;
    return pack_rgb(static_cast<int>(60.0f * k), static_cast<int>(96.0f * k), static_cast<int>(62.0f * k));
  });
}

Texture metal(std::uint32_t s) {
  const int n = 128;  // 0.5 m of painted steel
  return generate(n, n, 256.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float k = 1.0f + 0.1f * tile_value_noise(u * 4.0f, v * 0.25f, 32, s + 140) + 0.1f * grain(x, y, s + 141) +
                    0.05f * tile_fbm(u, v, 4, 3, s + 142);
    return pack_rgb(static_cast<int>(74.0f * k), static_cast<int>(84.0f * k), static_cast<int>(80.0f * k));
  });
}

Texture clouds(std::uint32_t s) {
  const int n = 512;  // density in the red channel
  return generate(n, n, 1.0f / 8.0f, [=](int x, int y) {
    const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
    const float f = tile_fbm(u, v, 4, 6, s + 150);
    const float d = smooth01((f - 0.02f) / 0.45f);
    const int c = static_cast<int>(d * 255.0f + 0.5f);
    return pack_rgb(c, c, c);
  });
}

}  // namespace

std::vector<Texture> make_street_textures(std::uint64_t seed) {
  const std::uint32_t s = hash_u32(static_cast<std::uint32_t>(seed) ^ hash_u32(static_cast<std::uint32_t>(seed >> 32)));
  std::vector<Texture> t(kTexCount);
  t[kTexAsphalt] = asphalt(s);
  t[kTexPaving] = paving(s);
  t[kTexKerb] = kerb(s);
  t[kTexGrass] = grass(s);
  t[kTexPlaster] = plaster(s);
  t[kTexBrickRed] = brick(s, true);
  t[kTexBrickYellow] = brick(s + 7, false);
  t[kTexStone] = stone(s);
  for (int k = 0; k < 4; ++k) t[kTexWindow0 + k] = window(s, k);
  t[kTexDoor0] = door(s, 0);
  t[kTexDoor1] = door(s, 1);
  t[kTexHedge] = hedge(s);
  t[kTexCardboard] = cardboard(s);
  t[kTexCrate] = crate(s);
  t[kTexPlastic] = plastic(s);
  t[kTexMetal] = metal(s);
  t[kTexClouds] = clouds(s);
  return t;
}

}  // namespace depthcue::sim::detail

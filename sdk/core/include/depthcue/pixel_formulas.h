// depthcue: the per-pixel formulas of the depth-cue pipeline, written once.
//
// Included by the CPU reference (sdk/core) and by the CUDA kernels (cuda/), where
// every function is __host__ __device__. Loops, tiling and memory layout stay in
// the two implementations; only the arithmetic of one pixel or one tap lives here,
// so the CPU reference still checks the parallel code. ALGORITHM.md is the
// specification; the equation numbers are the paper's.
//
// Thread-safety: pure functions.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "depthcue/params.h"

#if defined(__CUDACC__)
#define DC_HD __host__ __device__ __forceinline__
#else
#define DC_HD inline
#endif

namespace depthcue::px {

// ---------------------------------------------------------------------------
// Missing disparity (ALGORITHM.md: any value < 0 or non-finite is missing;
// producers write kMissing).
// ---------------------------------------------------------------------------
constexpr float kMissing = -1.0f;
constexpr float kFloatMax = 3.402823466e+38f;
DC_HD bool is_valid_disparity(float d) { return d >= 0.0f && d <= kFloatMax; }  // false for NaN, inf, < 0

// ---------------------------------------------------------------------------
// The à trous kernel h: 1-D cubic B-spline [1 4 6 4 1] / 16, 2-D as the outer
// product. At level i the taps are 2^i px apart. k in [-2, 2].
// ---------------------------------------------------------------------------
DC_HD float bspline_tap(int k) {
  return k == 0 ? 0.375f : ((k == 1 || k == -1) ? 0.25f : 0.0625f);
}
DC_HD int tap_spacing(int level) { return 1 << level; }

// ---------------------------------------------------------------------------
// exp(x) for x <= 0, the same formula on CPU and GPU (close, not bit-identical:
// both compilers fuse multiply-adds differently): e^x = 2^n e^r with the
// power of two built from exponent bits and e^r, |r| <= ln2/2, by a degree-6
// Taylor polynomial (relative error < 3e-7). Results below the smallest normal
// float (x < -87.33) are 0, as with flush-to-zero.
// ---------------------------------------------------------------------------
DC_HD float bits_to_float(std::int32_t i) {
#if defined(__CUDA_ARCH__)
  return __int_as_float(i);
#else
  float f;
  std::memcpy(&f, &i, sizeof f);
  return f;
#endif
}
DC_HD float exp_neg(float x) {
  // Branch-free (selects only), so that the CPU loops vectorise.
  const float keep = static_cast<float>(x > -87.33f);  // 0 below the normal range, also NaN
  x = x > -87.33f ? x : -87.33f;
  x = x < 0.0f ? x : 0.0f;
  // x = n ln2 + r, |r| <= ln2 / 2, with ln2 split in two (Cody-Waite) so that r is
  // exact to float rounding for every n.
  const int n = static_cast<int>(x * 1.44269504088896341f - 0.5f);  // round to nearest (x <= 0)
  const float fn = static_cast<float>(n);
  const float r = (x - fn * 0.693145751953125f) - fn * 1.428606765330187e-6f;
  float p = 1.3888889e-3f;        // 1/720
  p = p * r + 8.3333333e-3f;      // 1/120
  p = p * r + 4.1666667e-2f;      // 1/24
  p = p * r + 1.6666667e-1f;      // 1/6
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  return keep * p * bits_to_float((n + 127) << 23);
}

/// Range weight (eq. 3): w = exp(-dist2 / sigma); inv_sigma = 1 / sigma_i.
DC_HD float range_weight(float dist2, float inv_sigma) { return exp_neg(-dist2 * inv_sigma); }
/// sigma at level i: sigma_0 * 2^i (the paper doubles it per level).
DC_HD float level_sigma(float sigma0, int level) { return sigma0 * static_cast<float>(1 << level); }

// ---------------------------------------------------------------------------
// Colour: 8-bit sRGB <-> linear <-> XYZ (D65) <-> CIELAB. L in [0, 100].
// ---------------------------------------------------------------------------
struct Lab {
  float L, a, b;
};

DC_HD float srgb_to_linear(float c) {
  return c <= 0.04045f ? c * (1.0f / 12.92f) : powf((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}
DC_HD float linear_to_srgb(float c) {
  return c <= 0.0031308f ? 12.92f * c : 1.055f * powf(c, 1.0f / 2.4f) - 0.055f;
}
DC_HD float lab_f(float t) {
  // delta = 6/29; t > delta^3 ? cbrt(t) : t / (3 delta^2) + 4/29
  return t > 0.008856451679f ? cbrtf(t) : t * 7.787037037f + 0.137931034f;
}
DC_HD float lab_finv(float t) {
  return t > 0.206896552f ? t * t * t : (t - 0.137931034f) * 0.128418549f;
}
constexpr float kWhiteX = 0.95047f, kWhiteZ = 1.08883f;

DC_HD Lab linear_rgb_to_lab(float r, float g, float b) {
  const float x = 0.4124564f * r + 0.3575761f * g + 0.1804375f * b;
  const float y = 0.2126729f * r + 0.7151522f * g + 0.0721750f * b;
  const float z = 0.0193339f * r + 0.1191920f * g + 0.9503041f * b;
  const float fx = lab_f(x * (1.0f / kWhiteX));
  const float fy = lab_f(y);
  const float fz = lab_f(z * (1.0f / kWhiteZ));
  return {116.0f * fy - 16.0f, 500.0f * (fx - fy), 200.0f * (fy - fz)};
}
DC_HD void lab_to_linear_rgb(Lab c, float& r, float& g, float& b) {
  const float fy = (c.L + 16.0f) * (1.0f / 116.0f);
  const float fx = fy + c.a * (1.0f / 500.0f);
  const float fz = fy - c.b * (1.0f / 200.0f);
  const float x = kWhiteX * lab_finv(fx);
  const float y = lab_finv(fy);
  const float z = kWhiteZ * lab_finv(fz);
  r = 3.2404542f * x - 1.5371385f * y - 0.4985314f * z;
  g = -0.9692660f * x + 1.8760108f * y + 0.0415560f * z;
  b = 0.0556434f * x - 0.2040259f * y + 1.0572252f * z;
}
/// 8-bit sRGB -> Lab.
DC_HD Lab srgb8_to_lab(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  const float k = 1.0f / 255.0f;
  return linear_rgb_to_lab(srgb_to_linear(r * k), srgb_to_linear(g * k), srgb_to_linear(b * k));
}
/// [0, 1] -> 8-bit with clamping and rounding to nearest.
DC_HD std::uint8_t unit_to_u8(float v) {
  if (!(v > 0.0f)) v = 0.0f;  // also NaN -> 0
  if (v > 1.0f) v = 1.0f;
  return static_cast<std::uint8_t>(v * 255.0f + 0.5f);
}
/// Lab -> 8-bit sRGB, clamped to the sRGB gamut per channel.
DC_HD void lab_to_srgb8(Lab c, std::uint8_t& r, std::uint8_t& g, std::uint8_t& b) {
  float lr, lg, lb;
  lab_to_linear_rgb(c, lr, lg, lb);
  lr = lr < 0.0f ? 0.0f : lr;
  lg = lg < 0.0f ? 0.0f : lg;
  lb = lb < 0.0f ? 0.0f : lb;
  r = unit_to_u8(linear_to_srgb(lr));
  g = unit_to_u8(linear_to_srgb(lg));
  b = unit_to_u8(linear_to_srgb(lb));
}

// ---------------------------------------------------------------------------
// Recomposition (sec. 4).
// ---------------------------------------------------------------------------

/// Blur radius in px (eq. 22 with the scale s): r = k_px |1/z0 - 1/Z|, 1/Z = d / (f B).
DC_HD float blur_radius(float disparity, const DofModel& m) {
  return m.k_px * fabsf(m.inv_z0 - disparity * m.inv_fb);
}
/// True where Z(p) <= z0 (the pixel is at or in front of the focus plane).
DC_HD bool in_front_of_focus(float disparity, const DofModel& m) {
  return disparity * m.inv_fb >= m.inv_z0;
}
/// The disparity that sets the blur radius (sec. 4, "removing blur discontinuities";
/// choice): the blurred U_c where U_c lies at or in front of the focus plane, else the
/// sharp D_c. Deciding with U_c lets a defocused foreground's blur spread over the
/// focused background beside it (no hard silhouette) while the background away from
/// the edge, and everything behind the focus, keeps D_c's sharp edges.
DC_HD float blur_disparity(float dc, float uc, const DofModel& m) {
  return (uc >= 0.0f && in_front_of_focus(uc, m)) ? uc : dc;
}
/// The defocus level eta' = max(log2 r, 0): 0 for r <= 1 (sharp), N or more = every
/// detail level removed. It is also the desaturation measure b(p) (eq. 27 erratum).
DC_HD float defocus_level(float r) { return r > 1.0f ? log2f(r) : 0.0f; }
/// beta_i (eq. 20, erratum): 0 for i < floor(eta), 1 - (eta - floor(eta)) at
/// i = floor(eta), 1 above; in closed form saturate(i + 1 - eta).
DC_HD float level_beta(int i, float eta) {
  const float v = static_cast<float>(i) + 1.0f - eta;
  return v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
}
/// The blend weight of the local-contrast image (eq. 25, with beta_0).
DC_HD float contrast_blend_theta(float beta0) { return 0.5f * (1.0f + tanhf(5.0f * (beta0 - 0.5f))); }
/// Depth-based desaturation factor on a, b (eq. 27, erratum): 1 / (1 + b / xi).
DC_HD float desaturation_factor(float defocus, float xi) { return 1.0f / (1.0f + defocus / xi); }

}  // namespace depthcue::px

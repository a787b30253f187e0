// depthcue: the per-pixel formulas of our SGM, written once.
//
// Included by the scalar reference (sdk/stereo) and by the CUDA kernels
// (cuda/stereo), where every function is __host__ __device__. Loops, memory
// layout and the SIMD form of the path recurrence stay in the two
// implementations; what a census bit is, what a cost is, the P2 rule, the
// uniqueness test, the parabola and the confidence live here, so the reference
// still checks the parallel code. docs/STEREO.md is the specification.
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>

#include "depthcue/pixel_formulas.h"  // DC_HD, px::kMissing

namespace depthcue::stereo::sgm {

/// Grey value of an 8-bit RGB pixel: (77 R + 150 G + 29 B + 128) >> 8 (BT.601 weights
/// in 1/256, rounded). The same on every backend that matches grey values.
DC_HD std::uint32_t luma8(std::uint32_t r, std::uint32_t g, std::uint32_t b) {
  return (77u * r + 150u * g + 29u * b + 128u) >> 8;
}

/// Census window: 9 wide (dx in [-4, 4]) x 7 high (dy in [-3, 3]).
constexpr int kCensusRadiusX = 4;
constexpr int kCensusRadiusY = 3;

/// 9x7 census of the pixel p: one bit per neighbour q != p, row by row (dy, then
/// dx, ascending), the first neighbour in the most significant of the 62 bits;
/// bit = I(q) < I(p). `at(dx, dy)` returns I(p + (dx, dy)) with the image's edge
/// replicated (clamped coordinates), so every pixel has a full window.
template <class At>
DC_HD std::uint64_t census_9x7(const At& at) {
  const std::uint32_t c = at(0, 0);
  std::uint64_t bits = 0;
  for (int dy = -kCensusRadiusY; dy <= kCensusRadiusY; ++dy)
    for (int dx = -kCensusRadiusX; dx <= kCensusRadiusX; ++dx) {
      if (dx == 0 && dy == 0) continue;
      bits = (bits << 1) | (at(dx, dy) < c ? 1u : 0u);
    }
  return bits;
}

/// Centre-symmetric 9x7 census: one bit per pair (q, q') = (p + o, p - o) for the
/// 31 offsets o of the window's first half (dy < 0, or dy = 0 and dx < 0), in the
/// same order; bit = I(p + o) < I(p - o).
template <class At>
DC_HD std::uint64_t census_cs_9x7(const At& at) {
  std::uint64_t bits = 0;
  for (int dy = -kCensusRadiusY; dy <= 0; ++dy)
    for (int dx = -kCensusRadiusX; dx <= kCensusRadiusX; ++dx) {
      if (dy == 0 && dx >= 0) break;
      bits = (bits << 1) | (at(dx, dy) < at(-dx, -dy) ? 1u : 0u);
    }
  return bits;
}

DC_HD int popcount64(std::uint64_t v) {
#if defined(__CUDA_ARCH__)
  return __popcll(v);
#else
  return __builtin_popcountll(v);
#endif
}

/// The cost of a disparity whose right pixel lies outside the right image (the left
/// border's band): a third of the census length `max_cost` (20 of 62 bits, 10 of 31),
/// below the ~half of the bits that two unrelated windows differ in. The paths then
/// carry a surface's disparity from where it matches into the band where its match
/// has left the right image, the winner there lies outside, and the left-right check
/// leaves the pixel to the refinement's fill from the surface beside it. The census
/// length itself as that cost would make any wrong disparity inside the image
/// cheaper than the true one outside, so the band would take far values that pass the check
/// (docs/STEREO_EVAL.md, "The left border's band").
DC_HD int outside_cost(int max_cost) { return max_cost / 3; }

/// The matching cost of left pixel x at disparity index k (disparity d = dmin + k):
/// the Hamming distance of the census of x and of the right pixel x - d, or
/// outside_cost(max_cost) where x - d lies outside the right image.
DC_HD int matching_cost(std::uint64_t left_census, std::uint64_t right_census, bool inside, int max_cost) {
  return inside ? popcount64(left_census ^ right_census) : outside_cost(max_cost);
}

/// Intensity-adaptive P2 for a path step whose two pixels differ by `diff` grey
/// levels (8-bit units): max(p1, p2 * s / (s + diff)), integer division.
DC_HD int adaptive_p2(int p1, int p2, int scale, int diff) {
  const int v = p2 * scale / (scale + diff);
  return v > p1 ? v : p1;
}
/// The 8-bit intensity used by adaptive P2: 16-bit samples >> 8.
DC_HD int intensity8(std::uint32_t sample, bool is16) { return static_cast<int>(is16 ? sample >> 8 : sample); }

/// The value that marks a disparity index beyond num_disparities in the GPU's
/// padded SIMD lanes: larger than any real path cost (<= 62 + 4000), and eight of
/// them still fit 16 bits.
constexpr std::uint32_t kBigCost = 0x1FFF;

/// Uniqueness (OpenCV's rule): false (reject) when the best cost `s2` among the
/// disparities more than 1 from the winner satisfies s2 * (100 - u) < s0 * 100.
/// `s2` = UINT32_MAX when there is no such disparity.
DC_HD bool is_unique(std::uint32_t s0, std::uint32_t s2, int uniqueness_ratio) {
  if (s2 == 0xFFFFFFFFu) return true;
  return static_cast<std::uint64_t>(s2) * static_cast<std::uint64_t>(100 - uniqueness_ratio) >=
         static_cast<std::uint64_t>(s0) * 100u;
}

/// Sub-pixel offset in (-0.5, 0.5] of the parabola through (k-1, sm), (k, s0),
/// (k+1, sp), where s0 is the minimum (sm > s0 <= sp): (sm - sp) / (2 (sm + sp - 2 s0)).
/// One IEEE division of exact integers, so it has the same bits everywhere.
DC_HD float subpixel_offset(std::uint32_t sm, std::uint32_t s0, std::uint32_t sp) {
  const int num = static_cast<int>(sm) - static_cast<int>(sp);
  int den = static_cast<int>(sm) + static_cast<int>(sp) - 2 * static_cast<int>(s0);
  if (den < 1) den = 1;
#if defined(__CUDA_ARCH__)
  return __fdiv_rn(static_cast<float>(num), static_cast<float>(2 * den));
#else
  return static_cast<float>(num) / static_cast<float>(2 * den);
#endif
}

/// The output disparity: dmin + k (+ the sub-pixel offset).
DC_HD float disparity_value(int dmin, int k, float offset) {
#if defined(__CUDA_ARCH__)
  return __fadd_rn(static_cast<float>(dmin + k), offset);
#else
  return static_cast<float>(dmin + k) + offset;
#endif
}

/// Confidence in [0, 1]: (s2 - s0) / s2, the relative margin of the winner over the
/// best disparity more than 1 px away (1 where there is none, 0 where s2 = 0).
DC_HD float confidence(std::uint32_t s0, std::uint32_t s2) {
  if (s2 == 0xFFFFFFFFu) return 1.0f;
  if (s2 == 0) return 0.0f;
#if defined(__CUDA_ARCH__)
  return __fdiv_rn(static_cast<float>(s2 - s0), static_cast<float>(s2));
#else
  return static_cast<float>(s2 - s0) / static_cast<float>(s2);
#endif
}

/// Left-right consistency of a left pixel with integer disparity index k whose
/// right pixel has index kr (-1: none): |k - kr| <= max_diff.
DC_HD bool lr_consistent(int k, int kr, int max_diff) {
  if (kr < 0) return false;
  const int d = k > kr ? k - kr : kr - k;
  return d <= max_diff;
}

/// Speckle filter: two accepted 4-neighbours belong to one region when their
/// disparities differ by at most `range` px.
DC_HD bool speckle_connected(float a, float b, float range) { return fabsf(a - b) <= range; }

/// Median of n (1..9) values: sorts them in place (insertion sort, exact) and
/// returns the lower median v[(n - 1) / 2].
DC_HD float median_of(float* v, int n) {
  for (int i = 1; i < n; ++i) {
    const float t = v[i];
    int j = i - 1;
    while (j >= 0 && v[j] > t) {
      v[j + 1] = v[j];
      --j;
    }
    v[j + 1] = t;
  }
  return v[(n - 1) / 2];
}

/// Bilinear sample for the rectification remap at (sx, sy) (source px, pixel
/// centres at integers) of one channel; taps outside the source count as 0
/// (OpenCV's BORDER_CONSTANT with value 0). `at(x, y)` reads an inside tap.
/// Explicitly rounded products and sums (no FMA contraction), so the CPU and the
/// GPU give the same bits; the result is rounded to the nearest integer and
/// clamped to [0, max_value].
template <class At>
DC_HD std::uint32_t bilinear_sample(const At& at, int width, int height, float sx, float sy,
                                    std::uint32_t max_value) {
#if defined(__CUDA_ARCH__)
#define DC_MUL(a, b) __fmul_rn((a), (b))
#define DC_ADD(a, b) __fadd_rn((a), (b))
#else
#define DC_MUL(a, b) ((a) * (b))
#define DC_ADD(a, b) ((a) + (b))
#endif
  if (!(sx > -1.0f && sy > -1.0f && sx < static_cast<float>(width) && sy < static_cast<float>(height)))
    return 0;  // also NaN
  const float fx0 = floorf(sx), fy0 = floorf(sy);
  const int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
  const float ax = DC_ADD(sx, -fx0), ay = DC_ADD(sy, -fy0);
  const float bx = DC_ADD(1.0f, -ax), by = DC_ADD(1.0f, -ay);
  auto tap = [&](int x, int y) -> float {
    return (x >= 0 && y >= 0 && x < width && y < height) ? static_cast<float>(at(x, y)) : 0.0f;
  };
  const float top = DC_ADD(DC_MUL(bx, tap(x0, y0)), DC_MUL(ax, tap(x0 + 1, y0)));
  const float bot = DC_ADD(DC_MUL(bx, tap(x0, y0 + 1)), DC_MUL(ax, tap(x0 + 1, y0 + 1)));
  float v = DC_ADD(DC_ADD(DC_MUL(by, top), DC_MUL(ay, bot)), 0.5f);
#undef DC_MUL
#undef DC_ADD
  if (!(v > 0.0f)) return 0;
  const float m = static_cast<float>(max_value);
  if (v >= m) return max_value;
  return static_cast<std::uint32_t>(v);
}

}  // namespace depthcue::stereo::sgm

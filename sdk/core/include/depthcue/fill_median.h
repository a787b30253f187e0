// depthcue: the refined disparity of the product (Params::refinement =
// Refinement::kFillMedian; docs/ALGORITHM.md, "The refined disparity"): the
// background fill of every hole, then a colour-weighted median over the holes.
//
//   1. Background fill (KITTI's devkit rule): a hole pixel takes the smaller
//      (farther) of its row's nearest valid values to the left and right (the one
//      there is at a row's ends); a row with no valid pixel takes the nearest
//      filled row above, else below. Occlusions and mismatches go to the background.
//   2. Weighted median over each hole pixel p (valid input pixels keep their value):
//      among the filled values of the (2r + 1)^2 window, each tap q weighted by
//         w(q) = ws(|q - p|^2) * wc(||rgb(q) - rgb(p)||^2 >> 4)
//      with integer tables ws = round(256 exp(-d^2 / (2 sigma_space^2))) and
//      wc = round(256 exp(-16 i / (6 sigma_color^2))) (sigma_color in 8-bit levels
//      per channel), the value is the smallest tap value v whose taps at or below v
//      carry at least half of the total weight (ceil(total / 2)). The colour term
//      moves a hole pixel onto the surface its colour belongs to and removes the
//      fill's streaks.
// The weights are integers of the 8-bit input, so the CPU and the GPU compute the
// same weights and, summing integers, the same median whatever their order: the
// per-pixel function below is shared by both.
//
// Thread-safety: the functions are reentrant; FillMedianTables is a value.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue {

/// The largest window radius (the tables and the GPU's per-thread arrays are sized for it).
constexpr int kFillMedianMaxRadius = 8;
constexpr int kFillMedianMaxTaps = (2 * kFillMedianMaxRadius + 1) * (2 * kFillMedianMaxRadius + 1);
/// Entries of the colour table: ||rgb difference||^2 <= 3 * 255^2, indexed >> 4.
constexpr int kFillMedianColourEntries = 3 * 255 * 255 / 16 + 1;

/// The integer weight tables of one parameter set.
struct FillMedianTables {
  int radius = 0;
  std::int32_t space[kFillMedianMaxTaps] = {};         ///< (dy + r) * (2r + 1) + (dx + r)
  std::int32_t colour[kFillMedianColourEntries] = {};  ///< by ||rgb(q) - rgb(p)||^2 >> 4
};

/// Fills `t` for radius [1, kFillMedianMaxRadius], sigma_color (8-bit levels) and
/// sigma_space (px), both > 0 (Params::validate() checks them).
void make_fill_median_tables(int radius, float sigma_color, float sigma_space, FillMedianTables* t);

namespace px {

/// Orders non-negative floats (filled disparities) as unsigned integers.
DC_HD std::uint32_t ordered_bits(float v) {
#if defined(__CUDA_ARCH__)
  return __float_as_uint(v);
#else
  std::uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
#endif
}

/// A side of a hole without a valid pixel in its row (background_fill_hole).
constexpr float kNoFillValue = -2.0f;

/// Background fill's value for a hole whose nearest valid disparities to the left
/// and right in its row are `left` and `right` (kNoFillValue: none that side): the
/// smaller (farther) of the two, the left one on a tie (they differ only for -0.0
/// against 0.0); the one there is at a row's ends; px::kMissing in a row with
/// none. The one rule of the CPU and the GPU.
DC_HD float background_fill_hole(float left, float right) {
  if (left != kNoFillValue) return right != kNoFillValue ? (right < left ? right : left) : left;
  return right != kNoFillValue ? right : kMissing;
}

/// The weight of a tap whose space weight is `space_weight` (the space table's
/// entry) and whose colour differs from the centre's by (dr, dg, db): the one
/// formula of the CPU and the GPU.
DC_HD std::int32_t fill_median_weight(std::int32_t space_weight, const std::int32_t* colour, int dr, int dg, int db) {
  return space_weight * colour[(dr * dr + dg * dg + db * db) >> 4];
}

/// The same for tap `tap` ((dy + r) * (2r + 1) + (dx + r)) of the space table.
DC_HD std::int32_t fill_median_weight(const std::int32_t* space, const std::int32_t* colour, int tap, int dr, int dg,
                                      int db) {
  return fill_median_weight(space[tap], colour, dr, dg, db);
}

/// The weighted median of hole pixel (x, y) (see the file comment): `filled` the
/// background-filled map (row stride in floats), `rgb` the 8-bit RGB image (row
/// stride in bytes, 3 channels). Returns filled(x, y) where no tap carries weight.
/// `vals` and `wts` hold kFillMedianMaxTaps entries (scratch).
DC_HD float fill_median_at(const float* filled, int filled_stride, const std::uint8_t* rgb, int rgb_stride, int width,
                           int height, int x, int y, const std::int32_t* space, const std::int32_t* colour, int r,
                           float* vals, std::int32_t* wts) {
  const std::uint8_t* c0 = rgb + static_cast<long long>(y) * rgb_stride + 3 * x;
  const int R = c0[0], G = c0[1], B = c0[2];
  int n = 0;
  std::int32_t total = 0;
  std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const int yy = y + dy;
    if (yy < 0 || yy >= height) continue;
    const float* frow = filled + static_cast<long long>(yy) * filled_stride;
    const std::uint8_t* crow = rgb + static_cast<long long>(yy) * rgb_stride;
    for (int dx = -r; dx <= r; ++dx) {
      const int xx = x + dx;
      if (xx < 0 || xx >= width) continue;
      const float v = frow[xx];
      if (!is_valid_disparity(v)) continue;
      const int dr = crow[3 * xx] - R, dg = crow[3 * xx + 1] - G, db = crow[3 * xx + 2] - B;
      const std::int32_t wt = fill_median_weight(space, colour, (dy + r) * (2 * r + 1) + (dx + r), dr, dg, db);
      if (wt == 0) continue;
      vals[n] = v;
      wts[n] = wt;
      ++n;
      total += wt;
      const std::uint32_t b = ordered_bits(v);
      lo = b < lo ? b : lo;
      hi = b > hi ? b : hi;
    }
  }
  if (n == 0) return filled[static_cast<long long>(y) * filled_stride + x];
  // The smallest t with S(t) = sum of the weights of the taps <= t at least half:
  // S only steps at tap values, so t is one of them.
  const std::int32_t half = total - total / 2;
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    std::int32_t s = 0;
    for (int i = 0; i < n; ++i) s += ordered_bits(vals[i]) <= mid ? wts[i] : 0;
    if (s >= half) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  return bits_to_float(static_cast<std::int32_t>(lo));
}

}  // namespace px

namespace cpu {

/// Step 1 (the background fill) of `raw` (missing: < 0 or non-finite) into *filled
/// (resized); px::kMissing only where the whole map is missing. `row_scratch`, if
/// given, is reused (no allocation once it has the height).
void background_fill(ImageView<const float> raw, ImageF* filled, std::vector<char>* row_scratch = nullptr);

/// Steps 1 and 2: the refined map of `raw` guided by the 8-bit RGB image `rgb` (3
/// channels) of the same size, with `tables` (make_fill_median_tables) into *out
/// (resized); `filled` and `row_scratch` are scratch for step 1.
void fill_median(ImageView<const std::uint8_t> rgb, ImageView<const float> raw, const FillMedianTables& tables,
                 ImageF* filled, ImageF* out, std::vector<char>* row_scratch = nullptr);

}  // namespace cpu
}  // namespace depthcue

// The product's refined disparity: background fill, then a colour-weighted median
// over the holes. See depthcue/fill_median.h.
#include "depthcue/fill_median.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace depthcue {

void make_fill_median_tables(int radius, float sigma_color, float sigma_space, FillMedianTables* t) {
  t->radius = radius;
  const int side = 2 * radius + 1;
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx)
      t->space[(dy + radius) * side + (dx + radius)] = static_cast<std::int32_t>(
          std::lround(256.0 * std::exp(-static_cast<double>(dx * dx + dy * dy) / (2.0 * sigma_space * sigma_space))));
  // ||difference||^2 / 3 is the mean squared channel difference.
  for (int i = 0; i < kFillMedianColourEntries; ++i)
    t->colour[i] = static_cast<std::int32_t>(
        std::lround(256.0 * std::exp(-16.0 * i / (6.0 * static_cast<double>(sigma_color) * sigma_color))));
}

namespace cpu {

void background_fill(ImageView<const float> raw, ImageF* filled, std::vector<char>* row_scratch) {
  const int w = raw.width, h = raw.height;
  filled->resize(w, h, 1);
  std::vector<char> own;
  std::vector<char>& row_has = row_scratch ? *row_scratch : own;
  row_has.assign(static_cast<std::size_t>(h), 0);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    float* o = filled->row(y);
    for (int x = 0; x < w; ++x) o[x] = px::is_valid_disparity(raw.at(x, y)) ? raw.at(x, y) : px::kMissing;
    int first = -1, last = -1;
    for (int x = 0; x < w; ++x)
      if (px::is_valid_disparity(o[x])) {
        if (first < 0) first = x;
        last = x;
      }
    if (first < 0) continue;
    row_has[static_cast<std::size_t>(y)] = 1;
    // Interior holes: the smaller (farther) of the two neighbours.
    int prev = first;
    for (int x = first + 1; x <= last; ++x) {
      if (!px::is_valid_disparity(o[x])) continue;
      if (x > prev + 1) {
        const float v = px::background_fill_hole(o[prev], o[x]);
        for (int i = prev + 1; i < x; ++i) o[i] = v;
      }
      prev = x;
    }
    // Row ends: the nearest valid value.
    const float before = px::background_fill_hole(px::kNoFillValue, o[first]);
    const float after = px::background_fill_hole(o[last], px::kNoFillValue);
    for (int x = 0; x < first; ++x) o[x] = before;
    for (int x = last + 1; x < w; ++x) o[x] = after;
  }
  // Rows with nothing valid take the nearest filled row above, else below.
  int last_good = -1;
  for (int y = 0; y < h; ++y) {
    if (row_has[static_cast<std::size_t>(y)]) {
      last_good = y;
    } else if (last_good >= 0) {
      std::copy_n(filled->row(last_good), w, filled->row(y));
      row_has[static_cast<std::size_t>(y)] = 2;
    }
  }
  int next_good = -1;
  for (int y = h - 1; y >= 0; --y) {
    if (row_has[static_cast<std::size_t>(y)] == 1) {
      next_good = y;
    } else if (row_has[static_cast<std::size_t>(y)] == 0 && next_good >= 0) {
      std::copy_n(filled->row(next_good), w, filled->row(y));
    }
  }
}

void fill_median(ImageView<const std::uint8_t> rgb, ImageView<const float> raw, const FillMedianTables& tables,
                 ImageF* filled, ImageF* out, std::vector<char>* row_scratch) {
  const int w = raw.width, h = raw.height;
  background_fill(raw, filled, row_scratch);
  out->resize(w, h, 1);
  const ImageView<const float> fv = filled->cview();
  const float* fbase = fv.data;
  const int fstride = static_cast<int>(fv.stride);
  const int rstride = static_cast<int>(rgb.stride);
#pragma omp parallel
  {
    float vals[kFillMedianMaxTaps];
    std::int32_t wts[kFillMedianMaxTaps];
#pragma omp for schedule(dynamic, 8)
    for (int y = 0; y < h; ++y) {
      const float* frow = filled->row(y);
      float* orow = out->row(y);
      for (int x = 0; x < w; ++x) {
        if (px::is_valid_disparity(raw.at(x, y)) || !px::is_valid_disparity(frow[x])) {
          orow[x] = frow[x];
          continue;
        }
        orow[x] = px::fill_median_at(fbase, fstride, rgb.data, rstride, w, h, x, y, tables.space, tables.colour,
                                     tables.radius, vals, wts);
      }
    }
  }
}

}  // namespace cpu
}  // namespace depthcue

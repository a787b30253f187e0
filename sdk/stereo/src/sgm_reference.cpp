// The scalar reference SGM. See depthcue/stereo/sgm_reference.h and docs/STEREO.md.
#include "depthcue/stereo/sgm_reference.h"

#include <algorithm>
#include <cstdlib>

#include "depthcue/stereo/sgm_formulas.h"

namespace depthcue::stereo::ref {

void census(const Image<std::uint16_t>& grey, CensusType type, CensusImage* out) {
  const int w = grey.width(), h = grey.height();
  out->resize(w, h, 1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      auto at = [&](int dx, int dy) -> std::uint32_t {
        const int xx = std::clamp(x + dx, 0, w - 1);
        const int yy = std::clamp(y + dy, 0, h - 1);
        return grey.at(xx, yy);
      };
      out->at(x, y) = type == CensusType::k9x7 ? sgm::census_9x7(at) : sgm::census_cs_9x7(at);
    }
  }
}

void cost_volume(const CensusImage& left, const CensusImage& right, int min_disparity, int n, int max_cost,
                 Volume<std::uint8_t>* cost) {
  const int w = left.width(), h = left.height();
  cost->resize(w, h, n);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* c = cost->at(x, y);
      const std::uint64_t cl = left.at(x, y);
      for (int k = 0; k < n; ++k) {
        const int xr = x - (min_disparity + k);
        const bool inside = xr >= 0 && xr < w;
        c[k] = static_cast<std::uint8_t>(sgm::matching_cost(cl, inside ? right.at(xr, y) : 0, inside, max_cost));
      }
    }
  }
}

namespace {

// L_r at p from the predecessor's L (prev, with its minimum) and the costs.
inline void path_step(const std::uint8_t* c, const std::uint16_t* prev, int n, int p1, int p2, std::uint16_t* out) {
  int m = 0x7FFFFFFF;
  for (int k = 0; k < n; ++k) m = std::min(m, static_cast<int>(prev[k]));
  const int mp2 = m + p2;
  for (int k = 0; k < n; ++k) {
    int best = std::min(static_cast<int>(prev[k]), mp2);
    if (k > 0) best = std::min(best, prev[k - 1] + p1);
    if (k + 1 < n) best = std::min(best, prev[k + 1] + p1);
    out[k] = static_cast<std::uint16_t>(c[k] + best - m);
  }
}

}  // namespace

void aggregate(const Volume<std::uint8_t>& cost, const Image<std::uint16_t>& grey_left, bool is16,
               const SgmParams& p, const PathDir* dirs, int ndirs, Volume<std::uint16_t>* sum) {
  const int w = cost.width, h = cost.height, n = cost.n;
  sum->resize(w, h, n);
  for (int di = 0; di < ndirs; ++di) {
    const int dx = dirs[di].dx, dy = dirs[di].dy;
    // L of the previous and the current row (the predecessor of a row's pixel is
    // in the previous row for dy != 0, in the same row for dy == 0).
    std::vector<std::uint16_t> prev_row(static_cast<std::size_t>(w) * n), cur_row(static_cast<std::size_t>(w) * n);
    auto p2_at = [&](int x, int y, int qx, int qy) {
      if (!p.adaptive_p2) return p.p2;
      const int a = sgm::intensity8(grey_left.at(x, y), is16);
      const int b = sgm::intensity8(grey_left.at(qx, qy), is16);
      return sgm::adaptive_p2(p.p1, p.p2, p.adaptive_p2_scale, std::abs(a - b));
    };
    auto accumulate = [&](int x, int y, const std::uint16_t* l) {
      std::uint16_t* s = sum->at(x, y);
      for (int k = 0; k < n; ++k) s[k] = static_cast<std::uint16_t>(s[k] + l[k]);
    };
    if (dy == 0) {
      // Horizontal: rows are independent; each row runs along x.
#pragma omp parallel for schedule(static)
      for (int y = 0; y < h; ++y) {
        std::vector<std::uint16_t> a(n), b(n);
        std::uint16_t* prev = a.data();
        std::uint16_t* cur = b.data();
        for (int i = 0; i < w; ++i) {
          const int x = dx > 0 ? i : w - 1 - i;
          const std::uint8_t* c = cost.at(x, y);
          if (i == 0) {
            for (int k = 0; k < n; ++k) cur[k] = c[k];
          } else {
            path_step(c, prev, n, p.p1, p2_at(x, y, x - dx, y), cur);
          }
          accumulate(x, y, cur);
          std::swap(prev, cur);
        }
      }
      continue;
    }
    // Vertical and diagonal: rows in path order; the pixels of a row only depend
    // on the previous row.
    for (int j = 0; j < h; ++j) {
      const int y = dy > 0 ? j : h - 1 - j;
#pragma omp parallel for schedule(static)
      for (int x = 0; x < w; ++x) {
        const std::uint8_t* c = cost.at(x, y);
        std::uint16_t* out = cur_row.data() + static_cast<std::size_t>(x) * n;
        const int qx = x - dx;
        if (j == 0 || qx < 0 || qx >= w) {
          for (int k = 0; k < n; ++k) out[k] = c[k];
        } else {
          path_step(c, prev_row.data() + static_cast<std::size_t>(qx) * n, n, p.p1, p2_at(x, y, qx, y - dy), out);
        }
        accumulate(x, y, out);
      }
      std::swap(prev_row, cur_row);
    }
  }
}

void winner_takes_all(const Volume<std::uint16_t>& sum, const SgmParams& p, WtaResult* out) {
  const int w = sum.width, h = sum.height, n = sum.n;
  out->best.resize(w, h, 1);
  out->disparity.resize(w, h, 1);
  out->confidence.resize(w, h, 1);
  out->right_best.resize(w, h, 1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::uint16_t* s = sum.at(x, y);
      int kb = 0;
      for (int k = 1; k < n; ++k)
        if (s[k] < s[kb]) kb = k;
      std::uint32_t s2 = 0xFFFFFFFFu;
      for (int k = 0; k < n; ++k)
        if (std::abs(k - kb) > 1) s2 = std::min<std::uint32_t>(s2, s[k]);
      const std::uint32_t s0 = s[kb];
      out->confidence.at(x, y) = sgm::confidence(s0, s2);
      if (!sgm::is_unique(s0, s2, p.uniqueness_ratio)) {
        out->best.at(x, y) = -1;
        out->disparity.at(x, y) = px::kMissing;
        continue;
      }
      float off = 0.0f;
      if (p.subpixel && kb > 0 && kb < n - 1) off = sgm::subpixel_offset(s[kb - 1], s0, s[kb + 1]);
      out->best.at(x, y) = static_cast<std::int16_t>(kb);
      out->disparity.at(x, y) = sgm::disparity_value(p.min_disparity, kb, off);
    }
    // Right view: for right pixel xr, the left pixels x = xr + min + k.
    for (int xr = 0; xr < w; ++xr) {
      int kb = -1;
      std::uint32_t sb = 0xFFFFFFFFu;
      for (int k = 0; k < n; ++k) {
        const int x = xr + p.min_disparity + k;
        if (x < 0 || x >= w) continue;
        const std::uint32_t v = sum.at(x, y)[k];
        if (v < sb) {
          sb = v;
          kb = k;
        }
      }
      out->right_best.at(xr, y) = static_cast<std::int16_t>(kb);
    }
  }
}

void remove_speckles(const ImageF& disparity, int window, int range, Image<std::uint8_t>* accepted) {
  const int w = disparity.width(), h = disparity.height();
  std::vector<int> label(static_cast<std::size_t>(w) * h, -1), stack;
  std::vector<int> sizes;
  const float r = static_cast<float>(range);
  for (int start = 0; start < w * h; ++start) {
    if (!accepted->at(start % w, start / w) || label[static_cast<std::size_t>(start)] >= 0) continue;
    const int id = static_cast<int>(sizes.size());
    int n = 0;
    stack.assign(1, start);
    label[static_cast<std::size_t>(start)] = id;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      ++n;
      const int x = i % w, y = i / w;
      const float d = disparity.at(x, y);
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int j = 0; j < 4; ++j) {
        if (nx[j] < 0 || ny[j] < 0 || nx[j] >= w || ny[j] >= h) continue;
        const int q = ny[j] * w + nx[j];
        if (label[static_cast<std::size_t>(q)] >= 0 || !accepted->at(nx[j], ny[j])) continue;
        if (!(sgm::speckle_connected(d, disparity.at(nx[j], ny[j]), r))) continue;
        label[static_cast<std::size_t>(q)] = id;
        stack.push_back(q);
      }
    }
    sizes.push_back(n);
  }
  for (int i = 0; i < w * h; ++i) {
    const int l = label[static_cast<std::size_t>(i)];
    if (l >= 0 && sizes[static_cast<std::size_t>(l)] <= window) accepted->at(i % w, i / w) = 0;
  }
}

void finish(const WtaResult& wta, const SgmParams& p, ImageF* disparity, ImageF* confidence) {
  const int w = wta.best.width(), h = wta.best.height();
  // Left-right check into an acceptance mask (a flag, not the value: with a
  // negative min_disparity a valid disparity may equal -1).
  Image<std::uint8_t> ok(w, h);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int k = wta.best.at(x, y);
      bool a = k >= 0;
      if (a && p.lr_check) {
        const int xr = x - (p.min_disparity + k);
        a = xr >= 0 && xr < w && sgm::lr_consistent(k, wta.right_best.at(xr, y), p.lr_max_diff);
      }
      ok.at(x, y) = a ? 1 : 0;
    }
  }
  // 3x3 median of the accepted values.
  ImageF med(w, h);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool a = ok.at(x, y) != 0;
      float out = a ? wta.disparity.at(x, y) : px::kMissing;
      if (a && p.median) {
        float v[9];
        int m = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= w || yy >= h || !ok.at(xx, yy)) continue;
            v[m++] = wta.disparity.at(xx, yy);
          }
        out = sgm::median_of(v, m);
      }
      med.at(x, y) = out;
    }
  }
  // Speckle filter on the (median-filtered) accepted values.
  if (p.speckle_window > 0) remove_speckles(med, p.speckle_window, p.speckle_range, &ok);
  disparity->resize(w, h, 1);
  if (confidence) confidence->resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool a = ok.at(x, y) != 0;
      disparity->at(x, y) = a ? med.at(x, y) : px::kMissing;
      if (confidence) confidence->at(x, y) = a ? wta.confidence.at(x, y) : 0.0f;
    }
}

Status compute(const StereoImage& left, const StereoImage& right, const SgmParams& p, ImageF* disparity,
               ImageF* confidence, Intermediates* keep) {
  if (Status s = validate(p); !s) return s;
  if (Status s = check_stereo_pair(left, right, "reference SGM"); !s) return s;
  Intermediates local;
  Intermediates& m = keep ? *keep : local;
  to_grey(left, &m.grey_left);
  to_grey(right, &m.grey_right);
  census(m.grey_left, p.census, &m.census_left);
  census(m.grey_right, p.census, &m.census_right);
  cost_volume(m.census_left, m.census_right, p.min_disparity, p.num_disparities, census_max_cost(p.census), &m.cost);
  const bool is16 = left.type == PixelType::kGrey16;
  const PathDir* dirs = p.paths == 8 ? kPaths8 : kPaths4;
  if (keep) {
    aggregate(m.cost, m.grey_left, is16, p, dirs, p.paths / 2, &m.forward_sum);
  }
  aggregate(m.cost, m.grey_left, is16, p, dirs, p.paths, &m.sum);
  winner_takes_all(m.sum, p, &m.wta);
  finish(m.wta, p, disparity, confidence);
  return Status::ok();
}

}  // namespace depthcue::stereo::ref
